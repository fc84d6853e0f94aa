"""Every error code a scan reader can raise, with its meaning, in one place.

The server maps codes to HTTP statuses (``unknown_format`` → 415, ``file_too_large`` → 413,
everything else → 422), so codes are stable strings; never rename one.
"""

from __future__ import annotations

from enum import StrEnum

from graphwrit3r.model.io.types import ScanFormatError


class ScanErrorCode(StrEnum):
    """Stable machine-readable codes carried by :class:`ScanFormatError`."""

    UNKNOWN_FORMAT = "unknown_format"
    FILE_TOO_LARGE = "file_too_large"
    FILE_UNREADABLE = "file_unreadable"
    TOO_MANY_ELEMENTS = "too_many_elements"
    PLY_HEADER_INVALID = "ply_header_invalid"
    PLY_HEADER_TOO_LARGE = "ply_header_too_large"
    TOO_MANY_PROPERTIES = "too_many_properties"
    PLY_TRUNCATED = "ply_truncated"
    PLY_BODY_INVALID = "ply_body_invalid"
    COUNT_MISMATCH = "count_mismatch"
    UNSUPPORTED_PROPERTY_TYPE = "unsupported_property_type"
    MISSING_PROPERTY = "missing_property"
    EMPTY_SCAN = "empty_scan"
    DECOMPRESSION_BOMB = "decompression_bomb"
    WRONG_MODALITY = "wrong_modality"
    SPZ_INVALID = "spz_invalid"
    SPLAT_INVALID = "splat_invalid"
    SUPERSPLAT_INVALID = "supersplat_invalid"
    SCENE_TOO_LARGE = "scene_too_large"
    TOO_MANY_VOXELS = "too_many_voxels"


ERROR_MEANINGS: dict[ScanErrorCode, str] = {
    ScanErrorCode.UNKNOWN_FORMAT: "the content matches no supported scan format (PLY, .splat, .spz)",
    ScanErrorCode.FILE_TOO_LARGE: "the file is larger than ReadLimits.max_file_bytes",
    ScanErrorCode.FILE_UNREADABLE: "the file does not exist or cannot be opened",
    ScanErrorCode.TOO_MANY_ELEMENTS: "a declared element count exceeds ReadLimits.max_elements",
    ScanErrorCode.PLY_HEADER_INVALID: "the PLY header is malformed (missing end_header, bad line, bad format)",
    ScanErrorCode.PLY_HEADER_TOO_LARGE: "the PLY header is longer than ReadLimits.max_header_bytes",
    ScanErrorCode.TOO_MANY_PROPERTIES: "a PLY element declares more properties than ReadLimits.max_properties",
    ScanErrorCode.PLY_TRUNCATED: "the PLY body ends before the declared elements do",
    ScanErrorCode.PLY_BODY_INVALID: "an ASCII PLY body holds values that are not numbers",
    ScanErrorCode.COUNT_MISMATCH: "the body holds more data than the header declares, or rows of the wrong width",
    ScanErrorCode.UNSUPPORTED_PROPERTY_TYPE: "a PLY property has an unknown type, or a list where scalars are needed",
    ScanErrorCode.MISSING_PROPERTY: "a required property (x/y/z, or a splat attribute) is absent",
    ScanErrorCode.EMPTY_SCAN: "no finite points or splats remain after cleaning",
    ScanErrorCode.DECOMPRESSION_BOMB: "decompressed data would exceed ReadLimits.max_decompressed_bytes",
    ScanErrorCode.WRONG_MODALITY: "a point cloud was asked for and the file holds splats, or the reverse",
    ScanErrorCode.SPZ_INVALID: "the .spz container or payload is malformed",
    ScanErrorCode.SPLAT_INVALID: "the .splat file size is not a positive multiple of 32 bytes",
    ScanErrorCode.SUPERSPLAT_INVALID: "a SuperSplat compressed PLY has inconsistent chunk/vertex/sh elements",
    ScanErrorCode.SCENE_TOO_LARGE: "the scan extends beyond the shared voxel grid",
    ScanErrorCode.TOO_MANY_VOXELS: "the scan occupies more voxels than the configured limit",
}


def scan_error(code: ScanErrorCode, message: str, **details: object) -> ScanFormatError:
    """Build (not raise) a typed error; ``details`` must be JSON-serialisable."""
    return ScanFormatError(str(code), message, dict(details))
