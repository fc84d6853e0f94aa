"""Ray Serve deployment (``graphwrit3r[ray]``): the same FastAPI app as ingress, the model as replicas.

The ingress deployment runs the unchanged app (routes, API keys, limits, storage, the job queue);
its job engine hands each decode to the model deployment through a :class:`RayModel`, and the
model replicas gather concurrent requests with ``@serve.batch`` into one ``generate_batch``. A model
replica that dies mid-job surfaces as :class:`ReplicaLost`: the job is queued again (the attempt
counts) or failed ``replica_lost``, never lost. ``serve run graphwrit3r.server.serve_ray:build_app``
or ``graphwrit3r serve --ray`` start it; deploy/ray/serve.yaml is the config-file form.
"""

from __future__ import annotations

import asyncio
import os
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from prometheus_client import Counter
from ray import serve
from ray.exceptions import ActorDiedError, ActorUnavailableError, RayActorError
from ray.serve.exceptions import BackPressureError
from ray.serve.handle import DeploymentHandle

from graphwrit3r.model import DecodeEvent
from graphwrit3r.schemas.graph import ModelInfo, SceneGraph

from .model_protocol import ReplicaLost, batch_generate_of, load_model
from .settings import ServerSettings

MODEL_DEPLOYMENT = "graphwrit3r-model"
INGRESS_DEPLOYMENT = "graphwrit3r-ingress"
LOST = (ActorDiedError, ActorUnavailableError, RayActorError)


@serve.deployment(
    name=MODEL_DEPLOYMENT,
    num_replicas=2,
    ray_actor_options={"num_cpus": 1},
    max_ongoing_requests=8,  # a batch of 4 decoding plus the next 4 gathering
    max_queued_requests=64,  # bounded: callers beyond it get BackPressureError, not an ever-growing queue
    health_check_period_s=10,
)
class ModelReplica:
    """One copy of the weights; concurrent ``generate`` calls are decoded together."""

    def __init__(self, model_dir: str | None, device: str | None, dtype: str | None, max_batch: int,
                 batch_wait_s: float, threads: int) -> None:
        import torch

        torch.set_num_threads(threads)
        self.model = load_model(Path(model_dir) if model_dir else None, device, dtype)
        self.model.warmup()
        self.replica = serve.get_replica_context().replica_id.unique_id
        self.generate.set_max_batch_size(max_batch)
        self.generate.set_batch_wait_timeout_s(batch_wait_s)

    def info(self) -> dict[str, Any]:
        return {**self.model.info.model_dump(mode="json"), "replica": self.replica, "pid": os.getpid()}

    @serve.batch(max_batch_size=4, batch_wait_timeout_s=0.02)
    async def generate(self, requests: list[dict[str, Any]]) -> list[dict[str, Any]]:
        graphs = await asyncio.to_thread(self._decode, requests)
        return [{"graph": g.model_dump(mode="json"), "replica": self.replica, "pid": os.getpid(),
                 "batch": len(requests)} for g in graphs]

    def _decode(self, requests: list[dict[str, Any]]) -> list[SceneGraph]:
        batch = batch_generate_of(self.model)
        if batch is not None:
            return batch(requests)
        graphs = []
        for request in requests:
            events = self.model.stream(**request)
            graphs.append(next(SceneGraph.model_validate(e.data["graph"]) for e in events if e.type == "graph"))
        return graphs

    def check_health(self) -> None:
        """Serve's health check: a replica whose weights are gone is restarted."""
        if self.model is None:
            raise RuntimeError("model not loaded")


class RayModel:
    """The job engine's model, decoding on the model deployment's replicas (blocking calls, per job)."""

    def __init__(self, handle: DeploymentHandle, on_result: Callable[[dict], None]) -> None:
        self.handle = handle
        self._on_result = on_result
        self._info: ModelInfo | None = None

    @property
    def info(self) -> ModelInfo:
        """Asked of a replica on first use (from the model-loading thread, never the event loop)."""
        if self._info is None:
            answer = self.handle.info.remote().result()
            self._info = ModelInfo(name=answer["name"], version=answer["version"])
        return self._info

    def warmup(self) -> None:
        pass  # each replica warms up before it joins the deployment

    def _call(self, requests: list[dict[str, Any]]) -> list[SceneGraph]:
        # one call per job, so the router spreads them over replicas and each replica batches its share
        pending = [self.handle.generate.remote(r) for r in requests]
        results = []
        for response in pending:
            try:
                result = response.result()
            except LOST as exc:
                raise ReplicaLost(f"{type(exc).__name__}: {exc}") from exc
            except BackPressureError as exc:
                raise ReplicaLost(f"model replicas are saturated: {exc}") from exc
            self._on_result(result)
            results.append(SceneGraph.model_validate(result["graph"]))
        return results

    def generate_batch(self, requests: list[dict[str, Any]], should_stop: Callable[[], bool] | None = None
                       ) -> list[SceneGraph]:
        return self._call(requests)

    def stream(self, point_cloud=None, gaussians=None, options=None, inputs=None, should_stop=None
               ) -> Iterator[DecodeEvent]:
        yield DecodeEvent("stage", {"stage": "decode"})
        graph = self._call([{"point_cloud": point_cloud, "gaussians": gaussians, "options": options,
                             "inputs": inputs}])[0]
        for obj in graph.objects:
            yield DecodeEvent("object", {"object": obj.model_dump(mode="json")})
        for rel in graph.relationships:
            yield DecodeEvent("relationship", {"relationship": rel.model_dump(mode="json")})
        yield DecodeEvent("graph", {"graph": graph})


@serve.deployment(
    name=INGRESS_DEPLOYMENT,
    num_replicas=1,  # more need a shared database (database_url) and a shared data dir
    ray_actor_options={"num_cpus": 0.5},
    max_ongoing_requests=64,
    max_queued_requests=64,
    health_check_period_s=10,
)
@serve.ingress()
class Ingress:
    """The FastAPI app, built inside the replica so its storage, threads and event loop live there."""

    def __init__(self, model: DeploymentHandle, settings: dict[str, Any]) -> None:
        self.model = model
        self.settings = ServerSettings(**settings)

    def __serve_build_asgi_app__(self):
        from .app import create_app

        app = create_app(self.settings, model=None, model_loader=lambda _: ray_model)
        metrics = app.state.graphwrit3r.metrics
        served = Counter("graphwrit3r_replica_jobs", "Jobs each model replica decoded.", ["replica"],
                         registry=metrics.registry)
        ray_model = RayModel(self.model, lambda result: served.labels(result["replica"]).inc())
        return app

    def check_health(self) -> None:
        """Serve restarts an ingress whose app is not ready (the same test as /readyz)."""
        try:
            app = self.app  # set by Serve once __serve_build_asgi_app__ returned
        except Exception:  # not built yet: nothing to judge
            return
        state = getattr(getattr(app, "state", None), "graphwrit3r", None)
        if state is not None and state.load_error:
            raise RuntimeError(state.load_error)


def build_app(args: dict[str, Any]) -> serve.Application:
    """The Serve application; ``args`` (``serve run ... key=value`` or the YAML's ``args``):

    ``model_dir``, ``device``, ``dtype``, ``num_replicas`` (2), ``num_cpus``/``num_gpus`` per model
    replica, ``max_batch`` (4), ``batch_wait_s`` (0.02), ``threads`` (torch threads per replica, 1),
    and ``settings``: a dict of ServerSettings for the ingress (data_dir, api_keys, max_queue, ...).
    """
    settings = dict(args.get("settings") or {})
    max_batch = int(args.get("max_batch", 4))
    replicas = int(args.get("num_replicas", 2))
    settings.setdefault("concurrency", max(1, replicas))  # ingress workers keep every replica fed
    settings.setdefault("max_batch", max_batch)
    settings.setdefault("warmup", False)
    actor = {"num_cpus": float(args.get("num_cpus", 1))}
    if args.get("num_gpus"):
        actor["num_gpus"] = float(args["num_gpus"])
    model = ModelReplica.options(num_replicas=replicas, ray_actor_options=actor).bind(
        args.get("model_dir"), args.get("device"), args.get("dtype"), max_batch,
        float(args.get("batch_wait_s", 0.02)), int(args.get("threads", 1)),
    )
    return Ingress.bind(model, settings)
