"""``?format=`` on ``GET /v1/scene-graphs/{id}``: dispatch to the converters that exist in this build."""

from __future__ import annotations

import importlib
import io
import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

import orjson

from graphwrit3r.schemas.export import GLB_MEDIA_TYPE, GRAPHML_MEDIA_TYPE
from graphwrit3r.schemas.graph import SceneGraph

from .errors import ApiError


class ExportFormat(StrEnum):
    JSON = "json"
    THREE_DSSG = "3dssg"
    SPARK_DSG = "spark-dsg"
    GRAPHML = "graphml"
    GLB = "glb"


class ThreeDssgPart(StrEnum):
    """One of the two 3DSSG benchmark files, for clients that want them one at a time."""

    OBJECTS = "objects"
    RELATIONSHIPS = "relationships"


@dataclass(frozen=True)
class Exporter:
    module: str
    function: str
    media_type: str
    suffix: str


# format -> converter; modules are imported only when asked for.
EXPORTERS: dict[ExportFormat, Exporter] = {
    ExportFormat.THREE_DSSG: Exporter("graphwrit3r.schemas.convert", "to_3dssg", "application/zip", ".3dssg.zip"),
    ExportFormat.SPARK_DSG: Exporter("graphwrit3r.schemas.export_spark", "to_spark_dsg_json", "application/json",
                                     ".sparkdsg.json"),
    ExportFormat.GRAPHML: Exporter("graphwrit3r.schemas.export", "to_graphml", GRAPHML_MEDIA_TYPE, ".graphml"),
    ExportFormat.GLB: Exporter("graphwrit3r.schemas.export", "to_glb", GLB_MEDIA_TYPE, ".glb"),
}

EXPORT_MEDIA_TYPES = sorted({e.media_type for e in EXPORTERS.values()} - {"application/json"})


@dataclass(frozen=True)
class RenderedGraph:
    body: bytes
    media_type: str
    filename: str | None = None


def _converter(fmt: ExportFormat) -> Callable[[SceneGraph], Any]:
    exporter = EXPORTERS[fmt]
    try:
        return getattr(importlib.import_module(exporter.module), exporter.function)
    except (ImportError, AttributeError) as exc:
        raise _unavailable(fmt, exc) from None


def _unavailable(fmt: ExportFormat, exc: Exception) -> ApiError:
    reason = str(exc) or type(exc).__name__
    return ApiError(501, "format_unavailable", f"export format {fmt.value!r} is not available in this build: {reason}",
                    {"format": fmt.value})


def _zip(files: dict[str, bytes]) -> bytes:
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        for name, data in files.items():
            info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))  # fixed: same graph, same bytes, same ETag
            info.compress_type = zipfile.ZIP_DEFLATED
            archive.writestr(info, data)
    return out.getvalue()


def export_media_type(fmt: ExportFormat, part: ThreeDssgPart | None = None) -> str:
    """What :func:`render_graph` answers with, known before converting (for ``Accept``)."""
    if fmt is ExportFormat.JSON or part is not None:
        return "application/json"
    return EXPORTERS[fmt].media_type


def render_graph(graph: SceneGraph, fmt: ExportFormat, part: ThreeDssgPart | None = None) -> RenderedGraph:
    """The graph in ``fmt``; 501 ``format_unavailable`` when that converter is not in this build.

    3DSSG is the benchmark's two files, ``objects.json`` and ``relationships.json``, in one zip, or
    just one of them with ``part``.
    """
    if part is not None and fmt is not ExportFormat.THREE_DSSG:
        raise ApiError(422, "invalid_part", "`part` applies to format=3dssg only", {"format": fmt.value})
    if fmt is ExportFormat.JSON:
        return RenderedGraph(orjson.dumps(graph.model_dump(mode="json")), "application/json")
    exporter = EXPORTERS[fmt]
    try:
        result = _converter(fmt)(graph)
    except ImportError as exc:  # an optional package the converter needs at call time (spark_dsg)
        raise _unavailable(fmt, exc) from None
    if fmt is ExportFormat.THREE_DSSG:
        files = {f"{name}.json": orjson.dumps(doc, option=orjson.OPT_INDENT_2) for name, doc in result.items()}
        if part is not None:
            return RenderedGraph(files[f"{part.value}.json"], "application/json", f"{graph.id}.{part.value}.json")
        return RenderedGraph(_zip(files), exporter.media_type, f"{graph.id}{exporter.suffix}")
    body = result if isinstance(result, bytes) else result.encode() if isinstance(result, str) else orjson.dumps(result)
    filename = None if exporter.media_type == "application/json" else f"{graph.id}{exporter.suffix}"
    return RenderedGraph(body, exporter.media_type, filename)
