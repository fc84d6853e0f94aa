"""The inference engine behind the routes: a durable bounded queue and worker threads.

Inference runs off the event loop, in ``settings.concurrency`` threads that claim queued jobs from
storage under a renewed lease. Claimed jobs are batched through the model's ``generate_batch`` when
it has one. Every state change is written to storage first, so a restart (or, with a shared
database, another replica once the lease expires) re-queues or fails, with a reason, whatever was in
flight — never loses it.
"""

from __future__ import annotations

import logging
import os
import socket
import threading
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from graphwrit3r.memory import release_free_memory
from graphwrit3r.model.io.types import GaussianSplat, PointCloud, ScanFormatError, scan_input
from graphwrit3r.schemas.api import ErrorInfo, JobEventType, JobStatus
from graphwrit3r.schemas.graph import ScanInput, SceneGraph
from graphwrit3r.schemas.options import GenerateOptions

from .errors import ApiError
from .events import EventLog
from .logs import request_id_var
from .metrics import ServerMetrics
from .model_protocol import BatchGenerate, ReplicaLost, ScanReader, SceneGraphModel, batch_generate_of
from .previews import PreviewStore
from .settings import ServerSettings
from .storage.base import IdempotencyHit, JobRecord, NewEvent, Storage, UploadedFile, utc_now
from .upload_store import DirectoryUploadStore, UploadStore

log = logging.getLogger("graphwrit3r.server.jobs")

PROGRESS_EVERY_S = 0.2
PRUNE_EVERY_S = 600.0  # how often the heartbeat drops the stored events of long-finished jobs


@dataclass
class PreparedScan:
    """Scans already read (and validated) by the upload request, so the worker need not re-read."""

    point_cloud: PointCloud | None = None
    gaussians: GaussianSplat | None = None
    inputs: list[ScanInput] = field(default_factory=list)

    @property
    def nbytes(self) -> int:
        total = 0
        for scan in (self.point_cloud, self.gaussians):
            if scan is not None:
                total += sum(a.nbytes for a in vars(scan).values() if hasattr(a, "nbytes"))
        return total


@dataclass
class _Running:
    cancel: threading.Event = field(default_factory=threading.Event)
    deadline: float = 0.0
    fence: int = 0
    progress_events: int = 0
    #: the lease is gone (expired and taken back): stop, and write nothing more for this job
    lost: threading.Event = field(default_factory=threading.Event)


class _LeaseLost(Exception):
    """A write was refused because this worker's claim on the job no longer holds."""


class _Abort(Exception):
    """Raised inside a worker to leave a job: ``outcome`` says how it ends."""

    def __init__(self, outcome: str) -> None:
        super().__init__(outcome)
        self.outcome = outcome


def read_uploads(reader: ScanReader, files: list[UploadedFile], store: UploadStore) -> PreparedScan:
    """Read each uploaded file with the readers; raises ScanFormatError with the readers' codes."""
    prepared = PreparedScan()
    for upload in files:
        with store.local(upload.path) as path:
            scan = reader(path)
        if upload.modality == "gaussians":
            if not isinstance(scan, GaussianSplat):
                raise ScanFormatError(
                    "wrong_modality",
                    f"{upload.filename!r} holds a point cloud, not Gaussian splats",
                    {"field": "gaussians"},
                )
            prepared.gaussians = scan
        else:
            if isinstance(scan, GaussianSplat):  # splat centres and colours are a valid point cloud
                scan = PointCloud(xyz=scan.xyz, rgb=scan.rgb, report=scan.report)
            prepared.point_cloud = scan
        prepared.inputs.append(scan_input(scan, Path(upload.filename).suffix.lstrip(".") or "unknown"))
    return prepared


class JobService:
    """Submit, cancel, and run jobs. Thread-safe; routes call it from the event loop.

    The queue is the storage's: workers claim queued jobs under a lease that a heartbeat thread
    renews, so with a shared database any replica's workers may run any replica's upload, and a
    replica that dies only delays its jobs until their leases run out.
    """

    def __init__(
        self,
        settings: ServerSettings,
        storage: Storage,
        events: EventLog,
        metrics: ServerMetrics,
        reader: ScanReader,
        uploads: UploadStore | None = None,
    ) -> None:
        self.settings = settings
        self.uploads = uploads or DirectoryUploadStore(settings.uploads_dir)
        self.storage = storage
        self.events = events
        self.metrics = metrics
        self.reader = reader
        self.owner = f"{socket.gethostname()}-{os.getpid()}-{uuid.uuid4().hex[:8]}"
        self.previews = PreviewStore(settings.data_dir / "previews")
        self._cond = threading.Condition()
        self._submitted = 0  # bumped by every local submit, so an idle worker claims at once
        self._running: dict[str, _Running] = {}
        self._prepared: dict[str, PreparedScan] = {}
        self._prepared_bytes = 0
        self._model: SceneGraphModel | None = None
        self._stopping = False
        self._abort = threading.Event()
        self._heartbeat_stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self._heartbeat: threading.Thread | None = None
        self._read_slots = threading.BoundedSemaphore(settings.max_concurrent_reads)

    # lifecycle
    def recover(self) -> None:
        """Take back jobs a previous process left running (on a shared database, only expired leases).

        Each such job loses an attempt; one out of attempts fails ``interrupted``. Queued jobs whose
        upload is gone fail ``upload_missing``.
        """
        self._settle_stale(include_live=not self.storage.shared)
        for job in self.storage.jobs_with_status([JobStatus.QUEUED]):
            missing = [f.filename for f in job.files if not self.uploads.exists(f.path)]
            if missing:
                self._finish(job, JobStatus.FAILED, ErrorInfo(
                    code="upload_missing", message="uploaded scan is gone from disk", details={"files": missing}
                ))
        self.metrics.queue_depth.set(self.queue_depth)
        log.info("recovered jobs", extra={"queued": self.queue_depth})

    def _settle_stale(self, include_live: bool) -> None:
        for job in self.storage.requeue_stale(self.settings.max_attempts, include_live):
            self.events.notify(job.id)
            if job.status is JobStatus.QUEUED:
                log.info("job re-queued: its lease ran out", extra={"job_id": job.id, "attempts": job.attempts})
                with self._cond:
                    self._submitted += 1
                    self._cond.notify()
            else:
                self._after_final(job)

    def start(self, model: SceneGraphModel) -> None:
        """Hand the (warmed-up) model to the workers and start them."""
        with self._cond:
            self._model = model
            for index in range(self.settings.concurrency):
                thread = threading.Thread(target=self._worker, name=f"graphwrit3r-worker-{index}", daemon=True)
                thread.start()
                self._threads.append(thread)
            if self._heartbeat is None:
                self._heartbeat = threading.Thread(target=self._beat, name="graphwrit3r-lease", daemon=True)
                self._heartbeat.start()
            self._cond.notify_all()

    def stop_accepting(self) -> None:
        """Refuse new uploads (503) and start no queued job; in-flight ones carry on."""
        with self._cond:
            self._stopping = True
            self._cond.notify_all()

    def shutdown(self, grace_s: float) -> None:
        """Stop taking jobs; let in-flight ones finish for ``grace_s``, then re-queue them."""
        self.stop_accepting()
        deadline = time.monotonic() + grace_s
        for thread in self._threads:
            thread.join(max(0.0, deadline - time.monotonic()))
        if any(t.is_alive() for t in self._threads):
            log.warning("in-flight jobs did not finish in the grace period; re-queueing them")
            self._abort.set()
            for thread in self._threads:
                thread.join(10.0)
        self._heartbeat_stop.set()
        if self._heartbeat is not None:
            self._heartbeat.join(10.0)

    def _beat(self) -> None:
        """Renew this process's leases, pass on cancel requests, and free jobs of dead workers."""
        every = max(0.05, self.settings.lease_s / 3)
        pruned = 0.0
        while not self._heartbeat_stop.wait(every):
            try:
                with self._cond:
                    held = {job_id: ctx.fence for job_id, ctx in self._running.items()}
                renewal = self.storage.renew_leases(self.owner, held, self.settings.lease_s)
                with self._cond:
                    for job_id in renewal.cancel | renewal.lost:
                        running = self._running.get(job_id)
                        if running is not None:
                            (running.lost if job_id in renewal.lost else running.cancel).set()
                for job_id in renewal.lost:
                    log.warning("lease lost: another worker may re-run this job; this run stops and writes nothing",
                                extra={"job_id": job_id})
                self._settle_stale(include_live=False)
                if time.monotonic() - pruned >= PRUNE_EVERY_S:
                    pruned = time.monotonic()
                    self.storage.prune_events(self.settings.event_retention_s)
                self.metrics.queue_depth.set(self.queue_depth)
            except Exception:  # a database hiccup must not end the heartbeat; the next beat retries
                log.exception("lease heartbeat failed")

    @property
    def queue_depth(self) -> int:
        return self.storage.count_jobs([JobStatus.QUEUED])

    @property
    def running_count(self) -> int:
        with self._cond:
            return len(self._running)

    # requests
    def check_accepting(self) -> None:
        """Raise the 503 ``submit`` would, before an upload is read (reading is the expensive part)."""
        self._refuse_if_full()

    def read(self, files: list[UploadedFile]) -> PreparedScan:
        """Read an upload inside the process-wide read budget (blocking; call it off the event loop).

        At most ``max_concurrent_reads`` uploads are parsed at once, so concurrent bombs cannot add
        up; a read that waits longer than ``read_wait_s`` gets 503 ``busy_reading``. Freed heap pages
        go back to the OS after every read, failed or not.
        """
        if not self._read_slots.acquire(timeout=self.settings.read_wait_s):
            raise ApiError(503, "busy_reading", "too many uploads are being read; try again later",
                           {"max_concurrent_reads": self.settings.max_concurrent_reads},
                           headers={"Retry-After": str(self.settings.retry_after_s)})
        try:
            return read_uploads(self.reader, files, self.uploads)
        finally:
            release_free_memory()  # before the slot is free: the next read must not stack on unreturned pages
            self._read_slots.release()

    def _refuse_if_full(self) -> None:
        if self._stopping:
            raise ApiError(503, "shutting_down", "the server is shutting down",
                           headers={"Retry-After": str(self.settings.retry_after_s)})
        depth = self.queue_depth
        if depth >= self.settings.max_queue:
            raise ApiError(
                503, "queue_full", f"{depth} jobs are waiting; try again later",
                {"queue_depth": depth, "max_queue": self.settings.max_queue},
                headers={"Retry-After": str(self.settings.retry_after_s)},
            )

    def submit(
        self, job_id: str, files: list[UploadedFile], options: GenerateOptions, prepared: PreparedScan | None
    ) -> JobRecord:
        """Queue a job (503 ``queue_full`` with Retry-After when the queue is at its limit)."""
        return self.submit_once(job_id, files, options, prepared)[0]

    def submit_once(
        self, job_id: str, files: list[UploadedFile], options: GenerateOptions, prepared: PreparedScan | None,
        idempotency_key: str | None = None, fingerprint: str = "",
    ) -> tuple[JobRecord, bool]:
        """Queue a job unless ``idempotency_key`` already names one; returns (the job, whether it is new).

        The same key with another request (``fingerprint``) is refused with 422 ``idempotency_key_reused``.
        """
        job = JobRecord(id=job_id, options=options, files=files)
        self._refuse_if_full()
        hit = self.storage.insert_job(job, idempotency_key, fingerprint)
        if hit is not None:
            return self.replay(idempotency_key or "", hit, fingerprint), False
        with self._cond:
            if prepared is not None and self._prepared_bytes + prepared.nbytes <= self.settings.prepared_cache_bytes:
                self._prepared[job.id] = prepared
                self._prepared_bytes += prepared.nbytes
            self._submitted += 1
            self._cond.notify()
        self.metrics.queue_depth.set(self.queue_depth)
        return job, True

    def replay(self, key: str, hit: IdempotencyHit, fingerprint: str) -> JobRecord:
        """The job an earlier request with this ``Idempotency-Key`` created, if it was the same request."""
        if hit.fingerprint != fingerprint:
            raise ApiError(422, "idempotency_key_reused",
                           "this Idempotency-Key was used with a different request; use a new key",
                           {"idempotency_key": key, "job_id": hit.job_id})
        job = self.storage.get_job(hit.job_id)
        if job is None:
            raise ApiError(409, "idempotency_key_orphaned", "the job this Idempotency-Key created is gone",
                           {"idempotency_key": key, "job_id": hit.job_id})
        return job

    def get(self, job_id: str) -> JobRecord | None:
        return self.storage.get_job(job_id)

    def cancel(self, job_id: str) -> JobRecord:
        """Cancel a queued job at once, or ask a running one (here or on another replica) to stop."""
        job = self.storage.get_job(job_id)
        if job is None:
            raise ApiError(404, "job_not_found", f"no job {job_id!r}")
        if job.status.is_final:
            return job
        if self._signal_running(job_id):
            return job
        done = self.storage.cancel_queued(job_id)
        if done is not None:
            with self._cond:
                self._drop_prepared(job_id)
            self._after_final(done)
            return done
        if not self._signal_running(job_id):  # claimed meanwhile, by another process
            self.storage.request_cancel(job_id)
        return self.storage.get_job(job_id) or job

    def _signal_running(self, job_id: str) -> bool:
        with self._cond:
            running = self._running.get(job_id)
        if running is not None:
            running.cancel.set()
        return running is not None

    # worker side
    def _worker(self) -> None:
        batch_generate = None
        while True:
            with self._cond:
                while not self._stopping and self._model is None:
                    self._cond.wait()
                if self._stopping:
                    return
                model, seen = self._model, self._submitted
            assert model is not None
            batch_generate = batch_generate_of(model) if self.settings.max_batch > 1 else None
            take = self.settings.max_batch if batch_generate is not None else 1
            try:
                jobs = self.storage.claim_jobs(self.owner, take, self.settings.lease_s)
            except Exception:  # the database is away: wait and retry rather than end the worker
                log.exception("claiming jobs failed")
                jobs = []
            if not jobs:
                with self._cond:
                    if not self._stopping and self._submitted == seen:
                        self._cond.wait(self.settings.queue_poll_s)
                continue
            ids = [job.id for job in jobs]
            with self._cond:
                contexts = {job.id: _Running(deadline=time.monotonic() + self.settings.inference_timeout_s,
                                             fence=job.fence) for job in jobs}
                self._running.update(contexts)
                prepared = {job_id: self._drop_prepared(job_id) for job_id in ids}
                self.metrics.running_jobs.set(len(self._running))
            self.metrics.queue_depth.set(self.queue_depth)
            try:
                for job in jobs:
                    self._begin(job)
                    self.events.notify(job.id)
                if len(jobs) > 1 and batch_generate is not None:
                    self._run_batch(model, batch_generate, jobs, contexts, prepared)
                else:
                    for job in jobs:
                        self.metrics.batch_size.observe(1)
                        self._run_one(model, job, contexts[job.id], prepared.get(job.id))
            except Exception:  # a bug here must not kill the worker thread
                log.exception("worker error")
            finally:
                with self._cond:
                    for job_id in ids:
                        self._running.pop(job_id, None)
                    self.metrics.running_jobs.set(len(self._running))
                release_free_memory()

    def _drop_prepared(self, job_id: str) -> PreparedScan | None:
        prepared = self._prepared.pop(job_id, None)
        if prepared is not None:
            self._prepared_bytes -= prepared.nbytes
        return prepared

    def _begin(self, job: JobRecord) -> None:
        """A claimed job (already running in storage, its ``running`` events stored with the claim)."""
        if job.started_at is not None:
            self.metrics.queue_wait_seconds.observe(max(0.0, (job.started_at - job.created_at).total_seconds()))

    def _publish(self, job: JobRecord, ctx: _Running, kind: JobEventType, data: dict) -> None:
        """Store one event of a running job under its claim; a refused write means the lease is lost."""
        if not self.storage.append_events(job.id, [(kind, data)], fence=ctx.fence):
            ctx.lost.set()
            raise _LeaseLost(job.id)
        self.events.notify(job.id)

    def _save(self, job: JobRecord, ctx: _Running) -> None:
        """Store a running job's stage and progress under its claim."""
        if not self.storage.save_claimed(job):
            ctx.lost.set()
            raise _LeaseLost(job.id)

    def _should_stop(self, ctx: _Running) -> Callable[[], bool]:
        return lambda: (ctx.cancel.is_set() or ctx.lost.is_set() or self._abort.is_set()
                        or time.monotonic() > ctx.deadline)

    def _outcome(self, ctx: _Running) -> str | None:
        if ctx.lost.is_set():
            return "lease_lost"
        if ctx.cancel.is_set():
            return "cancelled"
        if self._abort.is_set():
            return "requeue"
        if time.monotonic() > ctx.deadline:
            return "timeout"
        return None

    def _prepare(self, job: JobRecord, prepared: PreparedScan | None) -> PreparedScan:
        started = time.monotonic()
        if prepared is None:
            prepared = read_uploads(self.reader, job.files, self.uploads)
        self.metrics.stage_seconds.labels("read").observe(time.monotonic() - started)
        for entry in prepared.inputs:
            self.metrics.scan_elements.labels(entry.modality).observe(entry.kept)
        return prepared

    def _run_one(self, model: SceneGraphModel, job: JobRecord, ctx: _Running, prepared: PreparedScan | None) -> None:
        token = request_id_var.set(job.id)
        try:
            scans = self._prepare(job, prepared)
            graph = self._stream(model, job, ctx, scans)
            outcome = self._outcome(ctx)
            if outcome in ("cancelled", "timeout"):
                raise _Abort(outcome)
            self._succeed(job, graph, scans)
        except ScanFormatError as exc:
            self._finish(job, JobStatus.FAILED, ErrorInfo(code=exc.code, message=exc.message, details=exc.details))
        except Exception as exc:
            outcome = exc.outcome if isinstance(exc, _Abort) else self._outcome(ctx)
            self._end_abnormally(job, outcome, exc)
        finally:
            request_id_var.reset(token)

    def _end_abnormally(self, job: JobRecord, outcome: str | None, exc: Exception) -> None:
        if outcome == "lease_lost" or isinstance(exc, _LeaseLost):
            # another worker took the job back after this one's lease ran out: its run wins
            self.metrics.jobs.labels("lease_lost").inc()
            log.warning("lease lost; this run's result is dropped", extra={"job_id": job.id})
        elif outcome == "cancelled":
            self._finish(job, JobStatus.CANCELLED, ErrorInfo(code="cancelled", message="cancelled by request"))
        elif outcome == "requeue":
            self._requeue(job)
        elif isinstance(exc, ReplicaLost):
            self._replica_lost(job, exc)
        elif outcome == "timeout":
            self._finish(job, JobStatus.FAILED, ErrorInfo(
                code="inference_timeout",
                message=f"inference took longer than {self.settings.inference_timeout_s:g} s",
            ))
        else:
            log.exception("inference failed", exc_info=exc)
            self._finish(job, JobStatus.FAILED, ErrorInfo(
                code="inference_failed", message=f"{type(exc).__name__}: {exc}"[:500]
            ))

    def _replica_lost(self, job: JobRecord, exc: ReplicaLost) -> None:
        """Queue the job again (this attempt counts), or fail it ``replica_lost`` when out of attempts."""
        if job.attempts >= self.settings.max_attempts:
            self._finish(job, JobStatus.FAILED, ErrorInfo(
                code="replica_lost", message=f"the model replica decoding this job died, {job.attempts} time(s)",
                details={"attempts": job.attempts, "reason": str(exc)[:300]},
            ))
            return
        job.status, job.stage, job.started_at = JobStatus.QUEUED, None, None
        if not self.storage.save_claimed(job, events=[(JobEventType.STATUS, {"status": "queued", "replica_lost": True})]):
            log.warning("lease lost; the job is another worker's now", extra={"job_id": job.id})
            return
        self.events.notify(job.id)
        log.warning("model replica lost; job re-queued", extra={"job_id": job.id, "attempts": job.attempts})
        with self._cond:
            self._submitted += 1
            self._cond.notify()

    def _stream(self, model: SceneGraphModel, job: JobRecord, ctx: _Running, scans: PreparedScan) -> SceneGraph:
        should_stop = self._should_stop(ctx)
        stage: str | None = None  # reading was timed by _prepare; the model's stages follow
        stage_started = time.monotonic()
        decode_started, last_progress, tokens = time.monotonic(), 0.0, 0
        graph: SceneGraph | None = None
        for event in model.stream(
            point_cloud=scans.point_cloud,
            gaussians=scans.gaussians,
            options=job.options,
            inputs=scans.inputs,
            should_stop=should_stop,
        ):
            kind, data = event.type, dict(event.data)
            if kind == "stage":
                now = time.monotonic()
                if stage is not None:
                    self.metrics.stage_seconds.labels(stage).observe(now - stage_started)
                stage, stage_started = str(data.get("stage", "unknown")), now
                if stage == "decode":
                    decode_started = now
                job.stage = stage
                rooms = {k: int(data[k]) for k in ("rooms_done", "rooms") if k in data}  # partitioned scans
                job.progress.update(rooms)
                self._save(job, ctx)
                self._publish(job, ctx, JobEventType.STAGE, {"stage": stage} | rooms)
            elif kind == "progress":
                tokens = int(data.get("tokens", tokens))
                job.progress["tokens"] = tokens
                if (time.monotonic() - last_progress >= PROGRESS_EVERY_S
                        and ctx.progress_events < self.settings.event_history):
                    last_progress = time.monotonic()
                    ctx.progress_events += 1
                    self._publish(job, ctx, JobEventType.PROGRESS, {"tokens": tokens})
            elif kind == "object":
                if not job.progress.get("objects"):
                    self._observe_first_object(job)
                job.progress["objects"] = job.progress.get("objects", 0) + 1
                self._publish(job, ctx, JobEventType.OBJECT, data)
            elif kind == "relationship":
                job.progress["relationships"] = job.progress.get("relationships", 0) + 1
                self._publish(job, ctx, JobEventType.RELATIONSHIP, data)
            elif kind == "graph":
                graph = SceneGraph.model_validate(data["graph"])
            if should_stop():
                break
        if stage is not None:
            self.metrics.stage_seconds.labels(stage).observe(time.monotonic() - stage_started)
        if graph is None:
            outcome = self._outcome(ctx)
            if outcome is not None:
                raise _Abort(outcome)
            raise RuntimeError("model stream ended without a graph")
        elapsed = time.monotonic() - decode_started
        self.metrics.job_tokens.observe(tokens)
        if tokens and elapsed > 0:
            self.metrics.tokens.inc(tokens)
            self.metrics.tokens_per_second.observe(tokens / elapsed)
        return graph

    def _observe_first_object(self, job: JobRecord) -> None:
        if job.started_at is not None:
            self.metrics.first_object_seconds.observe(max(0.0, (utc_now() - job.started_at).total_seconds()))

    def _run_batch(
        self,
        model: SceneGraphModel,
        batch_generate: BatchGenerate,
        jobs: list[JobRecord],
        contexts: dict[str, _Running],
        prepared: dict[str, PreparedScan | None],
    ) -> None:
        """Decode several queued jobs together; on any batch error fall back to one by one."""
        ready: list[tuple[JobRecord, PreparedScan]] = []
        for job in jobs:
            try:
                ready.append((job, self._prepare(job, prepared.get(job.id))))
            except ScanFormatError as exc:
                self._finish(job, JobStatus.FAILED, ErrorInfo(code=exc.code, message=exc.message,
                                                              details=exc.details))
        held = []
        for job, scans in ready:
            job.stage = "decode"
            try:
                self._save(job, contexts[job.id])
                self._publish(job, contexts[job.id], JobEventType.STAGE, {"stage": "decode"})
            except _LeaseLost as exc:
                self._end_abnormally(job, "lease_lost", exc)
                continue
            held.append((job, scans))
        ready = held
        if not ready:
            return
        started = time.monotonic()
        stops = [self._should_stop(contexts[job.id]) for job, _ in ready]
        try:
            graphs = batch_generate([
                {"point_cloud": s.point_cloud, "gaussians": s.gaussians, "inputs": s.inputs,
                 "options": j.options}
                for j, s in ready
            ], should_stop=lambda: any(stop() for stop in stops))
            if len(graphs) != len(ready):
                raise RuntimeError(f"generate_batch returned {len(graphs)} graphs for {len(ready)} requests")
        except Exception as exc:
            # A job's cancel, timeout or the shutdown abort stops the whole batch within one decode
            # step; the stopped jobs end at once and the others are decoded one by one.
            if any(stop() for stop in stops):
                log.info("batched decode stopped by a cancel, timeout or shutdown; the rest run one by one")
            else:
                log.exception("batched decode failed; decoding the jobs one by one")
            rest = []
            for job, scans in ready:
                outcome = self._outcome(contexts[job.id])
                if isinstance(exc, ReplicaLost):
                    self._end_abnormally(job, outcome, exc)
                elif outcome is None:
                    rest.append((job, scans))
                else:
                    self._end_abnormally(job, outcome, exc)
            for job, scans in rest:
                self._run_one(model, job, contexts[job.id], scans)
            return
        self.metrics.stage_seconds.labels("decode").observe(time.monotonic() - started)
        self.metrics.batch_size.observe(len(ready))
        for (job, scans), graph in zip(ready, graphs, strict=True):
            outcome = self._outcome(contexts[job.id])
            if outcome is not None:
                self._end_abnormally(job, outcome, RuntimeError(outcome))
                continue
            if graph.objects:
                self._observe_first_object(job)
            streamed = [(JobEventType.OBJECT, {"object": obj.model_dump(mode="json")}) for obj in graph.objects]
            streamed += [(JobEventType.RELATIONSHIP, {"relationship": rel.model_dump(mode="json")})
                         for rel in graph.relationships]
            if not self.storage.append_events(job.id, streamed, fence=contexts[job.id].fence):
                self._end_abnormally(job, "lease_lost", _LeaseLost(job.id))
                continue
            job.progress.update(objects=len(graph.objects), relationships=len(graph.relationships))
            self._succeed(job, graph, scans)

    def _succeed(self, job: JobRecord, graph: SceneGraph, scans: PreparedScan) -> None:
        if not graph.inputs and scans.inputs:
            graph = graph.model_copy(update={"inputs": scans.inputs})
        self.previews.save(graph.id, scans.point_cloud, scans.gaussians)  # before the graph: a link to it shows points
        job.graph_id = graph.id
        if not self._finish(job, JobStatus.SUCCEEDED, None, graph=graph):
            self.previews.delete(graph.id)
            return
        self.metrics.scene_objects.observe(len(graph.objects))
        self.metrics.scene_relationships.observe(len(graph.relationships))

    def _finish(self, job: JobRecord, status: JobStatus, error: ErrorInfo | None, graph: SceneGraph | None = None
                ) -> bool:
        """Store the final status with the graph and the last event, in one transaction: a client that
        has the graph (or the error) sees the job done. A claimed job is written only while its claim
        holds (False otherwise: another worker re-runs it, and this run's result is dropped)."""
        job.status, job.error, job.finished_at = status, error, utc_now()
        job.stage = None if status is not JobStatus.SUCCEEDED else "done"
        events: list[NewEvent] = [(JobEventType.GRAPH, {"graph_id": graph.id})] if graph is not None else []
        if error is not None:
            events.append((JobEventType.ERROR, {"status": status.value, "error": error.model_dump(mode="json")}))
        if job.fence:
            # the uploads go inside the transaction: whoever sees the final status finds them gone, and a
            # refused write (lost lease) leaves them for the re-run
            if not self.storage.save_claimed(job, graph, events, before_commit=lambda: self._delete_uploads(job)):
                self._end_abnormally(job, "lease_lost", _LeaseLost(job.id))
                return False
        else:  # never claimed (a queued job failed at recovery)
            self._delete_uploads(job)
            self.storage.put_job(job, events)
        self._after_final(job)
        return True

    def _after_final(self, job: JobRecord) -> None:
        """What follows a final status (and its events) in storage: followers woken, the metric, the upload removed."""
        self.events.notify(job.id)
        self.metrics.jobs.labels(job.status.value).inc()
        self._delete_uploads(job)
        log.info("job finished", extra={"job_id": job.id, "status": job.status.value})

    def _requeue(self, job: JobRecord) -> None:
        """Interrupted by shutdown: back to queued in storage, picked up by the next process."""
        job.status, job.stage, job.started_at = JobStatus.QUEUED, None, None
        job.attempts = max(0, job.attempts - 1)
        if self.storage.save_claimed(job, events=[(JobEventType.STATUS, {"status": "queued", "requeued": True})]):
            self.events.notify(job.id)
            log.info("job re-queued for the next start", extra={"job_id": job.id})

    def _delete_uploads(self, job: JobRecord) -> None:
        if self.settings.retain_uploads:
            return
        for upload in job.files:
            self.uploads.delete(upload.path)
