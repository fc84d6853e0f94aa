"""The readers' error codes become HTTP answers in one place (``server/errors.py``)."""

from __future__ import annotations

import pytest

from graphwrit3r.model.io.errors import ScanErrorCode
from graphwrit3r.model.io.types import ScanFormatError
from graphwrit3r.server.errors import scan_error_to_api


@pytest.mark.parametrize(("code", "status"), [
    (ScanErrorCode.UNKNOWN_FORMAT, 415),
    (ScanErrorCode.FILE_TOO_LARGE, 413),
    (ScanErrorCode.PLY_TRUNCATED, 422),
    ("not_a_code", 422),
])
def test_scan_errors_keep_their_code_and_get_their_status(code, status):
    error = scan_error_to_api(ScanFormatError(str(code), "message", {"limit": 3}))
    assert (error.status, error.code, error.message, error.details) == (status, str(code), "message", {"limit": 3})
