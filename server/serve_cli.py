"""``graphwrit3r serve``: load one set of weights, warm up, then serve HTTP until SIGINT/SIGTERM."""

from __future__ import annotations

import argparse
import threading
import time
from pathlib import Path

from pydantic import ValidationError

from graphwrit3r.cli_output import EXIT_BAD_INPUT, EXIT_USAGE, report

HTTP_DRAIN_S = 5  # open connections get this long once listening stops; in-flight jobs get shutdown_grace_s
DRAIN_POLL_S = 0.05


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--model", type=Path, default=None, help="Checkpoint directory (default: bundled model).")
    parser.add_argument("--host", default=None, help="Bind address (default 127.0.0.1).")
    parser.add_argument("--port", type=int, default=None, help="Port (default 8000).")
    parser.add_argument("--config", type=Path, default=None, help="Settings file (.toml or .json).")
    parser.add_argument("--data-dir", type=Path, default=None, help="Where the database and uploads live.")
    parser.add_argument("--device", default=None, help="torch device, e.g. cpu or cuda.")
    parser.add_argument("--dtype", default=None, help="float32, bfloat16, ...")
    parser.add_argument("--concurrency", type=int, default=None, help="Jobs decoded at the same time.")
    parser.add_argument("--api-key", action="append", default=None, dest="api_keys",
                        help="Require this API key (repeatable); auth is off when none is given.")
    parser.add_argument("--cors-origin", action="append", default=None, dest="cors_origins",
                        help="Allow this browser origin (repeatable; '*' for any).")
    parser.add_argument("--log-level", default=None)
    parser.add_argument("--ray", action="store_true",
                        help="Serve through Ray Serve: model replicas behind the same app (graphwrit3r[ray]).")
    parser.add_argument("--replicas", type=int, default=2, help="With --ray: model replicas (default 2).")
    parser.add_argument("--ray-address", default=None,
                        help="With --ray: join this Ray cluster (e.g. auto); default starts a local one.")


def run(args: argparse.Namespace) -> int:
    from .settings import load_settings

    try:
        settings = load_settings(
            args.config,
            model_dir=args.model, host=args.host, port=args.port, data_dir=args.data_dir, device=args.device,
            dtype=args.dtype, concurrency=args.concurrency, api_keys=args.api_keys, cors_origins=args.cors_origins,
            log_level=args.log_level,
        )
    except (FileNotFoundError, ValidationError) as exc:
        return report("serve", "invalid_settings", f"bad settings: {exc}", EXIT_USAGE)

    from .logs import configure_logging
    from .model_protocol import load_model

    configure_logging(settings.log_level)
    if args.ray:
        return _run_ray(args, settings)
    from graphwrit3r.memory import map_large_blocks

    map_large_blocks()  # concurrent reads must not stack unreturned arena pages (docs/hardening.md)
    try:
        model = load_model(settings.model_dir, settings.device, settings.dtype)
    except (FileNotFoundError, ValueError, OSError) as exc:
        which = f"model directory {settings.model_dir}" if settings.model_dir else "the bundled default model"
        return report("serve", "model_unavailable", f"cannot load {which}: {exc}. Pass --model DIR (or set "
                      "GRAPHWRIT3R_MODEL_DIR) to a checkpoint directory.", EXIT_BAD_INPUT)

    import uvicorn

    from .app import create_app

    app = create_app(settings, model=model)
    state = app.state.graphwrit3r

    from .http_protocol import MAX_REQUEST_HEAD_BYTES, JsonErrorH11Protocol

    class GracefulServer(uvicorn.Server):
        """On a stop signal, refuse new work and end event streams, but keep listening while jobs
        run (up to ``shutdown_grace_s``): a new upload then gets ``503 shutting_down`` with
        Retry-After instead of a refused connection, and clients can still fetch results. Then
        uvicorn stops listening and drains. A second signal stops at once."""

        draining = False

        def handle_exit(self, sig: int, frame: object) -> None:
            if self.draining:
                super().handle_exit(sig, frame)
                return
            self.draining = True
            state.begin_shutdown()
            threading.Thread(target=self._exit_when_drained, args=(sig, frame), name="graphwrit3r-drain",
                             daemon=True).start()

        def _exit_when_drained(self, sig: int, frame: object) -> None:
            while state.jobs is not None and state.jobs.running_count and time.monotonic() < state.shutdown_deadline:
                time.sleep(DRAIN_POLL_S)
            super().handle_exit(sig, frame)

    # loop named: the ray extra brings uvloop, which uvicorn's "auto" would pick over the tested asyncio loop
    config = uvicorn.Config(app, host=settings.host, port=settings.port, log_config=None, access_log=False,
                            timeout_graceful_shutdown=HTTP_DRAIN_S, http=JsonErrorH11Protocol, loop="asyncio",
                            h11_max_incomplete_event_size=MAX_REQUEST_HEAD_BYTES)
    GracefulServer(config).run()
    return 0


def _run_ray(args: argparse.Namespace, settings) -> int:
    """Start (or join) Ray, deploy the Serve app on settings.host:port, and block until a stop signal."""
    try:
        import ray
        from ray import serve

        from .serve_ray import build_app
    except ImportError as exc:
        return report("serve", "ray_unavailable", f"--ray needs the ray extra (pip install 'graphwrit3r[ray]'): {exc}",
                      EXIT_USAGE)
    import signal
    import threading

    from .serve_overload import install_in_environment

    install_in_environment(settings.retry_after_s)  # the proxy's own 503s get Retry-After (a local cluster)
    ray.init(address=args.ray_address, include_dashboard=False)
    serve.start(http_options={"host": settings.host, "port": settings.port})
    overrides = settings.model_dump(mode="json", exclude={"model_dir", "device", "dtype", "host", "port"},
                                    exclude_defaults=True)
    serve.run(build_app({"model_dir": str(settings.model_dir) if settings.model_dir else None,
                         "device": settings.device, "dtype": settings.dtype, "num_replicas": args.replicas,
                         "max_batch": settings.max_batch, "settings": overrides}), blocking=False)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    stop.wait()
    serve.shutdown()
    ray.shutdown()
    return 0
