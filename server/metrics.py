"""Prometheus metrics, one registry per app so several apps (tests) never collide."""

from __future__ import annotations

from prometheus_client import (
    CollectorRegistry,
    Counter,
    Gauge,
    GCCollector,
    Histogram,
    PlatformCollector,
    ProcessCollector,
    generate_latest,
)

LATENCY_BUCKETS = (0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30, 60, 120, 300, 600)
SIZE_BUCKETS = (0, 1, 2, 5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000, 10000)
ELEMENT_BUCKETS = (1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8)
TOKEN_BUCKETS = (16, 32, 64, 128, 256, 512, 1024, 2048, 4096, 8192, 16384)


class ServerMetrics:
    """Requests by route and status, latency per stage, queue depth and wait, tokens, scene sizes, the process."""

    def __init__(self) -> None:
        self.registry = CollectorRegistry()
        r = self.registry
        ProcessCollector(registry=r)  # process_cpu_seconds_total, process_resident_memory_bytes, open fds, ...
        PlatformCollector(registry=r)  # python_info
        GCCollector(registry=r)
        self.requests = Counter(
            "graphwrit3r_http_requests", "HTTP requests.", ["method", "route", "status"], registry=r
        )
        self.request_seconds = Histogram(
            "graphwrit3r_http_request_seconds", "HTTP latency.", ["method", "route"],
            buckets=LATENCY_BUCKETS, registry=r,
        )
        self.stage_seconds = Histogram(
            "graphwrit3r_stage_seconds", "Time per inference stage.", ["stage"], buckets=LATENCY_BUCKETS, registry=r
        )
        self.queue_depth = Gauge("graphwrit3r_queue_depth", "Jobs waiting for a worker.", registry=r)
        self.running_jobs = Gauge("graphwrit3r_running_jobs", "Jobs being decoded now.", registry=r)
        self.jobs = Counter("graphwrit3r_jobs", "Jobs that reached a final state.", ["status"], registry=r)
        self.tokens = Counter("graphwrit3r_generated_tokens", "Tokens decoded.", registry=r)
        self.tokens_per_second = Histogram(
            "graphwrit3r_tokens_per_second", "Decode speed per job.",
            buckets=(1, 5, 10, 25, 50, 100, 250, 500, 1000, 2500), registry=r,
        )
        self.scene_objects = Histogram(
            "graphwrit3r_scene_objects", "Objects per graph.", buckets=SIZE_BUCKETS, registry=r
        )
        self.scene_relationships = Histogram(
            "graphwrit3r_scene_relationships", "Relationships per graph.", buckets=SIZE_BUCKETS, registry=r
        )
        self.scan_elements = Histogram(
            "graphwrit3r_scan_elements", "Points or splats per uploaded scan.", ["modality"],
            buckets=ELEMENT_BUCKETS, registry=r,
        )
        self.queue_wait_seconds = Histogram(
            "graphwrit3r_queue_wait_seconds", "Time a job waited in the queue before a worker took it.",
            buckets=LATENCY_BUCKETS, registry=r,
        )
        self.first_object_seconds = Histogram(
            "graphwrit3r_time_to_first_object_seconds", "From a worker taking the job to its first object.",
            buckets=LATENCY_BUCKETS, registry=r,
        )
        self.job_tokens = Histogram(
            "graphwrit3r_decode_tokens_per_job", "Tokens decoded per job.", buckets=TOKEN_BUCKETS, registry=r
        )
        self.batch_size = Histogram(
            "graphwrit3r_batch_size", "Jobs decoded together.", buckets=(1, 2, 4, 8, 16, 32, 64), registry=r
        )

    def render(self) -> bytes:
        return generate_latest(self.registry)
