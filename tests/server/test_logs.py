"""configure_logging: whatever a library logs or warns reaches stderr as one JSON object per line."""

from __future__ import annotations

import logging
import sys
import warnings

import orjson
import pytest

from graphwrit3r.server.logs import configure_logging


@pytest.fixture
def restore_logging():
    root = logging.getLogger()
    saved = {name: (logging.getLogger(name).handlers[:], logging.getLogger(name).propagate)
             for name in ("", "graphwrit3r", "uvicorn", "uvicorn.error", "uvicorn.access", "python_multipart",
                          "transformers")}
    level = root.level
    yield
    logging.captureWarnings(False)
    for name, (handlers, propagate) in saved.items():
        logging.getLogger(name).handlers, logging.getLogger(name).propagate = handlers, propagate
    root.setLevel(level)


def test_library_logs_and_warnings_are_json_lines(restore_logging, capsys):
    configure_logging("INFO")
    logging.getLogger("graphwrit3r.server").info("ours")
    logging.getLogger("python_multipart.multipart").warning("Skipping data after last boundary")
    from transformers.utils import logging as hf_logging

    hf_logging.get_logger("transformers.modeling_utils").warning("some weights were not used")
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        import numpy as np

        np.array([1.0]) / np.array([0.0])  # RuntimeWarning: divide by zero
        warnings.warn("a library warning", UserWarning, stacklevel=1)
    sys.stderr.flush()
    lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    records = [orjson.loads(line) for line in lines]  # raises on any non-JSON line
    messages = " | ".join(r["message"] for r in records)
    for expected in ("ours", "Skipping data after last boundary", "some weights were not used", "divide by zero",
                     "a library warning"):
        assert expected in messages, messages
