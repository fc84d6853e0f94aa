"""Scan readers and writers: PLY point clouds, 3DGS / SuperSplat PLY, .splat, .spz."""

from graphwrit3r.model.io.errors import ERROR_MEANINGS, ScanErrorCode
from graphwrit3r.model.io.limits import ReadLimits
from graphwrit3r.model.io.ply_write import write_gaussians_ply, write_point_cloud_ply
from graphwrit3r.model.io.read import (
    FORMAT_MODALITY,
    detect_format,
    read_gaussians,
    read_point_cloud,
    read_scan,
)
from graphwrit3r.model.io.splat_format import write_splat_file
from graphwrit3r.model.io.spz import write_spz
from graphwrit3r.model.io.types import GaussianSplat, Modality, PointCloud, ReadReport, ScanFormatError

__all__ = [
    "ERROR_MEANINGS", "FORMAT_MODALITY", "GaussianSplat", "Modality", "PointCloud", "ReadLimits", "ReadReport",
    "ScanErrorCode", "ScanFormatError", "detect_format", "read_gaussians", "read_point_cloud", "read_scan",
    "write_gaussians_ply", "write_point_cloud_ply", "write_splat_file", "write_spz",
]
