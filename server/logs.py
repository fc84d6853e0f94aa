"""JSON log lines, each carrying the id of the request (or job) it belongs to."""

from __future__ import annotations

import contextvars
import logging
import os
import sys
from datetime import UTC, datetime
from typing import Any

import orjson

request_id_var: contextvars.ContextVar[str | None] = contextvars.ContextVar("request_id", default=None)

_STANDARD_ATTRS = set(vars(logging.makeLogRecord({}))) | {"message", "asctime", "color_message"}


class JsonFormatter(logging.Formatter):
    """One JSON object per line: time, level, logger, message, request_id, and any ``extra`` fields."""

    def format(self, record: logging.LogRecord) -> str:
        entry: dict[str, Any] = {
            "time": datetime.fromtimestamp(record.created, UTC).isoformat(timespec="milliseconds"),
            "level": record.levelname,
            "logger": record.name,
            "message": record.getMessage(),
            "request_id": request_id_var.get(),
        }
        for key, value in vars(record).items():
            if key not in _STANDARD_ATTRS and not key.startswith("_"):
                entry[key] = value
        if record.exc_info:
            entry["exception"] = self.formatException(record.exc_info)
        return orjson.dumps(entry, default=str).decode()


QUIET_LIBRARIES = ("python_multipart", "multipart", "transformers", "huggingface_hub", "urllib3", "filelock")
PROGRESS_BAR_OFF = {"TQDM_DISABLE": "1", "HF_HUB_DISABLE_PROGRESS_BARS": "1", "TRANSFORMERS_NO_ADVISORY_WARNINGS": "1"}


def configure_logging(level: str) -> None:
    """Make every line on stderr one JSON object, so log shippers never see a stray text line.

    The server's and uvicorn's loggers get the JSON handler; so does the root logger, which
    catches what libraries log (python-multipart, transformers) and, via ``captureWarnings``,
    Python warnings (numpy's among them). Progress bars (tqdm, from the Hugging Face stack) are
    switched off rather than logged, since they redraw one line many times.
    """
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(JsonFormatter())
    for name in ("graphwrit3r", "uvicorn", "uvicorn.error", "uvicorn.access"):
        logger = logging.getLogger(name)
        logger.handlers = [handler]
        logger.setLevel(level)
        logger.propagate = False
    root = logging.getLogger()
    root.handlers = [handler]
    root.setLevel(logging.WARNING)
    for name in QUIET_LIBRARIES:  # libraries keep their warnings, through the root's JSON handler
        logger = logging.getLogger(name)
        logger.handlers = []
        logger.propagate = True
    logging.captureWarnings(True)
    for key, value in PROGRESS_BAR_OFF.items():
        os.environ.setdefault(key, value)
    _route_transformers_logging()


def _route_transformers_logging() -> None:
    """transformers gives its logger a plain-text stderr handler on first use; send it to the root."""
    try:
        from transformers.utils import logging as hf_logging
    except ImportError:  # a model back-end without transformers
        return
    hf_logging.disable_default_handler()
    hf_logging.enable_propagation()
    hf_logging.disable_progress_bar()
