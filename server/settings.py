"""Server settings: flags override environment variables (``GRAPHWRIT3R_*``), which override a file.

One typed class so every limit the server enforces is named, documented and configurable.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pydantic import Field, field_validator
from pydantic_settings import (
    BaseSettings,
    JsonConfigSettingsSource,
    PydanticBaseSettingsSource,
    SettingsConfigDict,
    TomlConfigSettingsSource,
)

MiB = 1024 * 1024


class ServerSettings(BaseSettings):
    """Everything ``graphwrit3r serve`` can be told. Env names are ``GRAPHWRIT3R_<FIELD>``."""

    model_config = SettingsConfigDict(env_prefix="GRAPHWRIT3R_", extra="forbid", validate_default=True)

    # model
    model_dir: Path | None = Field(default=None, description="Checkpoint dir; None = bundled default.")
    device: str | None = None
    dtype: str | None = None
    # network
    host: str = "127.0.0.1"
    port: int = Field(default=8000, ge=0, le=65535)
    cors_origins: list[str] = Field(default_factory=list, description="Allowed browser origins; ['*'] = any.")
    api_keys: list[str] = Field(default_factory=list, description="Auth is on when non-empty.")
    docs_require_auth: bool = Field(
        default=False, description="With API keys on, /docs, /redoc and /openapi.json need a key too.",
    )
    # storage
    data_dir: Path = Path("graphwrit3r-data")
    retain_uploads: bool = Field(default=False, description="Keep uploaded scans after processing.")
    database_url: str | None = Field(
        default=None,
        description="postgresql://... to share jobs and graphs between replicas (needs graphwrit3r[postgres]);"
        " None = SQLite in data_dir. The data dir (uploads, previews) must then be shared storage too.",
    )
    lease_s: float = Field(
        default=30.0, gt=0,
        description="A running job's lease, renewed every third of it; a job whose worker stops renewing"
        " goes back to the queue after this.",
    )
    queue_poll_s: float = Field(
        default=1.0, gt=0, description="How often an idle worker looks for jobs other replicas queued."
    )
    # limits
    max_upload_bytes: int = Field(default=512 * MiB, ge=1, description="Per request, all parts together.")
    max_points: int = Field(default=5_000_000, ge=1, description="Beyond it scans are voxel-downsampled.")
    max_options_bytes: int = Field(default=1 * MiB, ge=1)
    max_concurrent_reads: int = Field(
        default=2, ge=1, description="Uploads parsed at the same time; more wait up to read_wait_s, then get 503."
    )
    read_wait_s: float = Field(default=10.0, ge=0, description="How long an upload waits for a read slot.")
    body_timeout_s: float = Field(
        default=60.0, gt=0, description="Longest wait for the next piece of an upload body; past it 408 body_timeout"
        " and the connection is closed.",
    )
    max_import_bytes: int = Field(default=32 * MiB, ge=1)
    max_queue: int = Field(default=16, ge=1, description="Queued jobs beyond which uploads get 503.")
    concurrency: int = Field(default=1, ge=1, le=64, description="Jobs decoded at the same time.")
    max_batch: int = Field(
        default=4, ge=1, le=64,
        description="Queued jobs batched through one decode: more scenes per second than one by one, since"
        " a batch shares each forward (bench/bench_decode.py measures the ratio).",
    )
    wait_timeout_s: float = Field(default=60.0, gt=0, description="?wait=true gives up (504) after this.")
    inference_timeout_s: float = Field(default=600.0, gt=0, description="A job is failed after this.")
    retry_after_s: int = Field(default=5, ge=1)
    max_page_size: int = Field(default=100, ge=1)
    max_search_graphs: int = Field(default=10_000, ge=1, description="Graphs one /v1/search looks at.")
    max_attempts: int = Field(default=2, ge=1, description="Restarts a job survives before it is failed.")
    shutdown_grace_s: float = Field(
        default=30.0, ge=0, description="Time in-flight jobs get to finish after a stop signal; meanwhile the"
        " server keeps listening and new uploads get 503 shutting_down.",
    )
    prepared_cache_bytes: int = Field(
        default=256 * MiB, ge=0, description="Scans read at upload kept in memory for the worker."
    )
    event_history: int = Field(
        default=10000, ge=1, description="Progress events stored per run of a job (objects, relationships and"
        " the final event are always stored).",
    )
    event_poll_s: float = Field(
        default=0.25, gt=0, description="How often an SSE stream looks for events another replica stored.",
    )
    event_retention_s: float = Field(
        default=86400.0, gt=0, description="A finished job's stored events are dropped this long after its last"
        " one; its stream then replays a summary (status, then the graph or the error).",
    )
    gzip_min_bytes: int = Field(default=1024, ge=0, description="Answers this big or bigger are gzipped on request.")
    # scans larger than one room (issue 30, model/tiling): partitioned, decoded per room, merged
    room_window_m: float = Field(default=14.0, gt=0, description="partition=auto splits scans wider than this (m).")
    max_floor_area_m2: float = Field(default=2500.0, gt=0, description="Partitioned scans beyond this plan area: 422.")
    max_rooms: int = Field(default=32, ge=1, le=256, description="Partitions into more regions than this: 422.")
    rooms_per_batch: int = Field(default=4, ge=1, le=64, description="Regions of one scan decoded together.")
    log_level: str = "INFO"
    warmup: bool = True

    def tiling_limits(self):
        """The partitioned path's limits, for the writer and the upload check."""
        from graphwrit3r.model.tiling.writer import TilingLimits

        return TilingLimits(room_window_m=self.room_window_m, max_area_m2=self.max_floor_area_m2,
                            max_regions=self.max_rooms, batch_regions=self.rooms_per_batch)

    @field_validator("log_level")
    @classmethod
    def _upper(cls, value: str) -> str:
        return value.upper()

    @classmethod
    def settings_customise_sources(
        cls,
        settings_cls: type[BaseSettings],
        init_settings: PydanticBaseSettingsSource,
        env_settings: PydanticBaseSettingsSource,
        dotenv_settings: PydanticBaseSettingsSource,
        file_secret_settings: PydanticBaseSettingsSource,
    ) -> tuple[PydanticBaseSettingsSource, ...]:
        sources: list[PydanticBaseSettingsSource] = [init_settings, env_settings]
        if settings_cls.model_config.get("toml_file"):
            sources.append(TomlConfigSettingsSource(settings_cls))
        if settings_cls.model_config.get("json_file"):
            sources.append(JsonConfigSettingsSource(settings_cls))
        return tuple(sources)

    @property
    def auth_enabled(self) -> bool:
        return bool(self.api_keys)

    @property
    def database_path(self) -> Path:
        return self.data_dir / "graphwrit3r.sqlite3"

    @property
    def uploads_dir(self) -> Path:
        return self.data_dir / "uploads"


def load_settings(config_file: Path | None = None, **overrides: Any) -> ServerSettings:
    """Build settings from ``overrides`` (flags), then env, then ``config_file`` (.toml or .json)."""
    overrides = {key: value for key, value in overrides.items() if value is not None}
    if config_file is None:
        return ServerSettings(**overrides)
    if not config_file.is_file():
        raise FileNotFoundError(f"settings file not found: {config_file}")
    key = "toml_file" if config_file.suffix == ".toml" else "json_file"

    class FileBackedSettings(ServerSettings):
        model_config = SettingsConfigDict(**{**ServerSettings.model_config, key: config_file})

    return ServerSettings.model_validate(FileBackedSettings(**overrides).model_dump())
