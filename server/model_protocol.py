"""What the server needs from a model, so tests and alternative back-ends can stand in for GraphWriter."""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

from graphwrit3r.model.io.types import GaussianSplat, PointCloud
from graphwrit3r.schemas.graph import ModelInfo, ScanInput, SceneGraph
from graphwrit3r.schemas.options import GenerateOptions


class DecodeEventLike(Protocol):
    """A stream event: "object" / "relationship" data hold JSON (published as they are); the
    "graph" event's ``data["graph"]`` is the ``SceneGraph`` (its JSON is accepted too)."""

    type: str
    data: dict[str, Any]


@runtime_checkable
class SceneGraphModel(Protocol):
    """``graphwrit3r.model.GraphWriter`` satisfies this; ``generate_batch`` is optional."""

    info: ModelInfo

    def warmup(self) -> None: ...

    def stream(
        self,
        point_cloud: PointCloud | None = None,
        gaussians: GaussianSplat | None = None,
        options: GenerateOptions | None = None,
        inputs: list[ScanInput] | None = None,
        should_stop: Callable[[], bool] | None = None,
    ) -> Iterator[DecodeEventLike]: ...


class ReplicaLost(RuntimeError):
    """The process decoding a job died (a remote model replica): the job may run again elsewhere."""


BatchGenerate = Callable[..., list[SceneGraph]]  # (requests, should_stop=None) -> one graph per request
ScanReader = Callable[[Path], PointCloud | GaussianSplat]


def batch_generate_of(model: SceneGraphModel) -> BatchGenerate | None:
    """The model's ``generate_batch`` when it has one (batching queued jobs is then possible)."""
    method = getattr(model, "generate_batch", None)
    return method if callable(method) else None


def default_scan_reader(max_file_bytes: int, max_points: int) -> ScanReader:
    """The readers' ``read_scan`` bound to the server's limits."""
    from graphwrit3r.model.io import read_scan

    return functools.partial(read_scan, limits=server_read_limits(max_file_bytes, max_points))


INFLATE_PER_UPLOAD_BYTE = 16  # gzip/zstd output allowed per uploaded byte (real splats compress 2-8x)
MIN_INFLATE_BYTES = 64 << 20


def server_read_limits(max_file_bytes: int, max_points: int):
    """Reader limits tied to the server's settings: inflated data is bounded by the upload limit,
    so a compressed bomb costs at most a fixed multiple of what the server accepts on the wire."""
    from graphwrit3r.model.io import ReadLimits
    from graphwrit3r.model.io.limits import GIB

    inflate = min(4 * GIB, max(MIN_INFLATE_BYTES, INFLATE_PER_UPLOAD_BYTE * max_file_bytes))
    return ReadLimits(max_file_bytes=max_file_bytes, max_points=max_points, max_decompressed_bytes=inflate)


def load_model(model_dir: Path | None, device: str | None, dtype: str | None) -> SceneGraphModel:
    """Load the GraphWriter weights once; raises FileNotFoundError/ValueError with a clear message."""
    from graphwrit3r.model import GraphWriter

    return GraphWriter.from_pretrained(model_dir, device=device, dtype=dtype)
