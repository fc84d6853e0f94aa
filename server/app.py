"""The app factory: wires settings, storage, the job engine, middleware, error handlers and routes."""

from __future__ import annotations

import asyncio
import logging
import threading
from collections.abc import AsyncIterator, Callable
from contextlib import asynccontextmanager
from pathlib import Path

from fastapi import FastAPI
from fastapi.middleware.cors import CORSMiddleware
from fastapi.middleware.gzip import GZipMiddleware
from fastapi.staticfiles import StaticFiles

from graphwrit3r import __version__

from .auth import DocsAuthMiddleware
from .body_limit import BodyLimitMiddleware
from .docs import install_offline_docs
from .errors import install_error_handlers
from .events import EventLog
from .head import HeadAsGetMiddleware
from .jobs import JobService
from .metrics import ServerMetrics
from .middleware import RequestContextMiddleware
from .model_protocol import ScanReader, SceneGraphModel, default_scan_reader, load_model
from .openapi import operation_id, truthful_openapi
from .routes import health, jobs, previews, query, scene_graphs
from .settings import ServerSettings
from .state import ServerState
from .storage import Storage, open_storage
from .upload_store import DirectoryUploadStore, UploadStore

log = logging.getLogger("graphwrit3r.server")

ModelLoader = Callable[[ServerSettings], SceneGraphModel]

UPLOAD_PATH = "/v1/scene-graphs"
VIEWER_DIR = Path(__file__).resolve().parent / "static"


def _default_loader(settings: ServerSettings) -> SceneGraphModel:
    return load_model(settings.model_dir, settings.device, settings.dtype)


def _bring_up_model(state: ServerState, model: SceneGraphModel | None, loader: ModelLoader) -> None:
    """Load (if needed) and warm up in a thread, so /healthz answers while /readyz says 503."""
    try:
        if model is None:
            model = loader(state.settings)
        state.model_info = model.info
        if hasattr(model, "tiling"):  # GraphWriter: the partitioned path's limits come from the settings
            model.tiling = state.settings.tiling_limits()
        if state.settings.warmup:
            model.warmup()
        assert state.jobs is not None
        state.jobs.start(model)
        state.ready = True
        log.info("model ready", extra={"model": model.info.model_dump()})
    except Exception as exc:  # reported on /readyz and in the log; the process stays up for probes
        state.load_error = f"{type(exc).__name__}: {exc}"
        log.exception("model failed to load")


def create_app(
    settings: ServerSettings | None = None,
    model: SceneGraphModel | None = None,
    model_loader: ModelLoader = _default_loader,
    reader: ScanReader | None = None,
    storage: Storage | None = None,
    upload_store: UploadStore | None = None,
) -> FastAPI:
    """Build the server. Pass ``model`` to serve an already-loaded model (the CLI and tests do);
    ``upload_store`` replaces the upload directory (``data_dir/uploads``)."""
    settings = settings or ServerSettings()
    state = ServerState(settings=settings, metrics=ServerMetrics())

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        settings.data_dir.mkdir(parents=True, exist_ok=True)
        settings.uploads_dir.mkdir(parents=True, exist_ok=True)
        state.storage = storage or open_storage(settings.database_url, settings.database_path)
        state.events = EventLog(asyncio.get_running_loop(), state.storage, settings.event_poll_s)
        state.jobs = JobService(settings, state.storage, state.events, state.metrics,
                                reader or default_scan_reader(settings.max_upload_bytes, settings.max_points),
                                upload_store or DirectoryUploadStore(settings.uploads_dir))
        state.jobs.recover()
        loader_thread = threading.Thread(target=_bring_up_model, args=(state, model, model_loader),
                                         name="graphwrit3r-model-load", daemon=True)
        loader_thread.start()
        try:
            yield
        finally:
            state.ready = False
            await asyncio.to_thread(loader_thread.join)
            await asyncio.to_thread(state.jobs.shutdown, state.remaining_grace_s())
            state.storage.close()
            log.info("server stopped")

    app = FastAPI(
        title="GraphWrit3R",
        version=__version__,
        description="Scene-graph inference: upload a point cloud and/or Gaussian splats, get a JSON scene graph.",
        lifespan=lifespan,
        docs_url=None,
        redoc_url=None,
        generate_unique_id_function=operation_id,
    )
    app.openapi = lambda: truthful_openapi(app)  # type: ignore[method-assign]
    app.state.graphwrit3r = state
    install_error_handlers(app)
    install_offline_docs(app)
    app.include_router(health.router)
    app.include_router(scene_graphs.router)
    app.include_router(previews.router)
    app.include_router(jobs.router)
    app.include_router(query.router)
    if (VIEWER_DIR / "index.html").is_file():  # the browser viewer, when this build bundles it
        app.mount("/viewer", StaticFiles(directory=VIEWER_DIR, html=True), name="viewer")
    app.add_middleware(BodyLimitMiddleware, max_bytes=settings.max_import_bytes, skip={UPLOAD_PATH})
    if settings.cors_origins:
        app.add_middleware(
            CORSMiddleware,
            allow_origins=settings.cors_origins,
            allow_methods=["GET", "POST", "DELETE", "OPTIONS"],
            allow_headers=["*"],
            expose_headers=["Location", "Retry-After", "X-Request-ID"],
        )
    if settings.docs_require_auth and settings.auth_enabled:
        app.add_middleware(DocsAuthMiddleware, keys=settings.api_keys)
    app.add_middleware(GZipMiddleware, minimum_size=settings.gzip_min_bytes)
    app.add_middleware(RequestContextMiddleware, metrics=state.metrics)
    app.add_middleware(HeadAsGetMiddleware)
    return app
