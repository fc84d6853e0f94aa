"""/metrics after one job: process collectors, request latency by route, queue wait, first object, tokens, batch."""

from __future__ import annotations

from prometheus_client.parser import text_string_to_metric_families


def _samples(text: str) -> dict[tuple[str, tuple[tuple[str, str], ...]], float]:
    return {(s.name, tuple(sorted(s.labels.items()))): s.value
            for family in text_string_to_metric_families(text) for s in family.samples}


def test_each_series_moves_after_a_job(api, scans, tmp_path):
    with api.threaded_app(tmp_path, api.ControlledModel()) as srv, srv.client() as client:
        before = _samples(client.get("/metrics").text)
        job_id = api.upload(client, {"point_cloud": scans["ply_binary"][1]}).json()["job_id"]
        assert api.wait_for_job(client, job_id)["status"] == "succeeded"
        after = _samples(client.get("/metrics").text)
    moved = lambda name, **labels: after.get((name, tuple(sorted(labels.items()))), 0) - before.get(  # noqa: E731
        (name, tuple(sorted(labels.items()))), 0)
    assert after[("process_cpu_seconds_total", ())] > 0 and after[("process_resident_memory_bytes", ())] > 0
    assert any(name == "python_info" for name, _ in after)
    assert moved("graphwrit3r_http_request_seconds_count", method="POST", route="/v1/scene-graphs") == 1
    assert moved("graphwrit3r_http_request_seconds_count", method="GET", route="/v1/jobs/{job_id}") >= 1
    assert moved("graphwrit3r_queue_wait_seconds_count") == 1
    assert moved("graphwrit3r_time_to_first_object_seconds_count") == 1
    assert moved("graphwrit3r_decode_tokens_per_job_count") == 1
    assert moved("graphwrit3r_decode_tokens_per_job_sum") == 20  # the fake model reports 20 tokens
    assert moved("graphwrit3r_batch_size_count") == 1 and moved("graphwrit3r_batch_size_sum") == 1
    for stage in ("read", "encode", "decode"):
        assert moved("graphwrit3r_stage_seconds_count", stage=stage) == 1, stage  # once per job, not twice
    assert moved("graphwrit3r_jobs_total", status="succeeded") == 1
