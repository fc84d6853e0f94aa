"""``graphwrit3r infer --server URL``: upload a scan to a running server and stream its progress.

``graphwrit3r/infer_cli.py`` calls :func:`run_remote` when ``--server`` is given; the
in-process path stays the default there.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from graphwrit3r.progress import REMOTE_STAGES, StageProgress, stages_for
from graphwrit3r.schemas import GenerateOptions, RelationPass
from graphwrit3r.schemas.api import JobEvent

from . import calls
from .cli_common import EXIT_OK, report_error, write_output
from .config import default_api_key
from .errors import GraphWriterError
from .sync_client import GraphWriterClient
from .uploads import GAUSSIANS_FIELD, guess_field


def run_remote(
    server_url: str,
    scan_path: str | Path | None,
    gaussians_path: str | Path | None,
    options: GenerateOptions | dict[str, Any] | None,
    out_path: str | Path | None,
    *,
    progress: bool | None = None,
) -> int:
    """Upload ``scan_path`` and/or ``gaussians_path``, follow the job, write the graph JSON.

    ``out_path`` None or ``-`` writes to stdout. ``progress`` None shows the stage bar only on a
    TTY; False also drops the summary line. A lone ``scan_path`` that holds splats (by name or PLY
    header) is uploaded as ``gaussians``. Returns the exit code of docs/cli.md.
    """
    try:
        opts = calls.options_json(options)  # fail on bad options before any upload
    except GraphWriterError as error:
        return report_error("infer", error)
    if scan_path is not None and gaussians_path is None and guess_field(scan_path) == GAUSSIANS_FIELD:
        scan_path, gaussians_path = None, scan_path
    parsed = GenerateOptions.model_validate_json(opts) if opts else GenerateOptions()
    separate = parsed.relation_pass is RelationPass.SEPARATE and parsed.objects is None
    bar = StageProgress(stages_for(REMOTE_STAGES, separate), enabled=progress)

    def on_event(event: JobEvent) -> None:
        bar.feed(event.type.value, event.data)

    try:
        with GraphWriterClient(server_url, api_key=default_api_key()) as client:
            accepted = client.submit(scan_path, gaussians_path, options)
            bar.stage("queued")
            graph = client.wait(accepted.job_id, on_event=on_event)
    except GraphWriterError as error:
        bar.close()
        return report_error("infer", error)
    bar.close()
    write_output((graph.model_dump_json(indent=2) + "\n").encode("utf-8"), out_path)
    if progress is False:
        return EXIT_OK
    where = "stdout" if out_path is None or str(out_path) == "-" else str(out_path)
    print(
        f"graph {graph.id}: {len(graph.objects)} objects, {len(graph.relationships)} relationships -> {where}",
        file=sys.stderr,
    )
    return EXIT_OK
