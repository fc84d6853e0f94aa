"""Plain-array containers the readers return and the rest of the model consumes.

Everything is in metres with z up, in the frame the file was written in (see each reader's
docstring for formats whose frame convention differs).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from graphwrit3r.schemas.errors import CodedError
from graphwrit3r.schemas.graph import ScanInput


class Modality(StrEnum):
    POINT_CLOUD = "point_cloud"
    GAUSSIANS = "gaussians"


class ScanFormatError(CodedError):
    """A scan that cannot be read. ``code`` is stable and machine-readable (e.g. ``ply_truncated``)."""


@dataclass
class ReadReport:
    """What a reader found and what cleaning did to it."""

    format: str
    count: int
    kept: int
    dropped: dict[str, int] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


def unit_colours(rgb8: np.ndarray) -> np.ndarray:
    """8-bit colours 0..255 as float32 in [0, 1] (cast and scale in one pass)."""
    return np.multiply(rgb8, np.float32(1.0 / 255.0), dtype=np.float32)


class _Colours:
    """``PointCloud.rgb``: always read as float32 in [0, 1], but may be set to uint8 0..255.

    Why: a reader can then hand a file's colour bytes over with one copy, and the float
    conversion (four times the bytes) runs only when something reads ``rgb``; code that just
    moves rows (cleaning, cropping) uses ``rgb_as_stored`` and never pays for it.
    """

    def __set_name__(self, owner: type, name: str) -> None:
        self._slot = "_" + name

    def __get__(self, obj: object, owner: type | None = None) -> np.ndarray:
        if obj is None:  # no class-level value, so the dataclass field stays required
            raise AttributeError(self._slot[1:])
        stored = obj.__dict__[self._slot]
        if stored.dtype == np.uint8:
            stored = unit_colours(stored)
            obj.__dict__[self._slot] = stored
        return stored

    def __set__(self, obj: object, value: np.ndarray) -> None:
        obj.__dict__[self._slot] = value


@dataclass
class PointCloud:
    """A coloured point cloud. ``rgb`` reads as float32 in [0, 1] (it may be given as uint8 0..255,
    converted on first read); ``has_color`` is False when grey was filled in."""

    xyz: np.ndarray  # [N, 3] float32
    rgb: np.ndarray = _Colours()  # [N, 3] float32 in [0, 1]; set as uint8 0..255 it converts on first read
    normals: np.ndarray | None = None  # [N, 3] float32
    has_color: bool = True
    report: ReadReport | None = None

    modality = Modality.POINT_CLOUD

    def __len__(self) -> int:
        return int(self.xyz.shape[0])

    @property
    def rgb_as_stored(self) -> np.ndarray:
        """The colours as held, without converting: uint8 0..255 straight from a file, else float32 in [0, 1]."""
        return self.__dict__["_rgb"]

    def write_ply(self, path: str | os.PathLike) -> None:
        """Binary PLY (what the clients upload for in-memory arrays, without importing the readers)."""
        from graphwrit3r.model.io.ply_write import write_point_cloud_ply

        write_point_cloud_ply(path, self)


@dataclass
class GaussianSplat:
    """Activated Gaussian-splat parameters, one row per splat.

    ``opacity`` in [0, 1] (after sigmoid), ``scale`` linear metres (after exp), ``quat`` unit
    quaternions w-first, ``rgb`` the degree-0 colour in [0, 1].
    """

    xyz: np.ndarray  # [N, 3] float32
    rgb: np.ndarray  # [N, 3] float32 in [0, 1]
    opacity: np.ndarray  # [N] float32 in [0, 1]
    scale: np.ndarray  # [N, 3] float32, metres
    quat: np.ndarray  # [N, 4] float32, (w, x, y, z), unit norm
    report: ReadReport | None = None

    modality = Modality.GAUSSIANS

    def __len__(self) -> int:
        return int(self.xyz.shape[0])

    def write_ply(self, path: str | os.PathLike) -> None:
        """INRIA 3DGS binary PLY (what the clients upload for in-memory arrays)."""
        from graphwrit3r.model.io.ply_write import write_gaussians_ply

        write_gaussians_ply(path, self)


Scan = PointCloud | GaussianSplat


def scan_input(scan: Scan, unread_format: str = "array") -> ScanInput:
    """The graph's record of one input, from its reader report (or its size when it was never read)."""
    report = scan.report
    return ScanInput(
        modality=scan.modality.value,
        format=report.format if report else unread_format,
        count=report.count if report else len(scan),
        kept=report.kept if report else len(scan),
        dropped=dict(report.dropped) if report else {},
    )
