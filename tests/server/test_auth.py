"""docs_require_auth: with API keys on, the API description needs a key too (a real uvicorn in a thread)."""

from __future__ import annotations

import pytest

DOCS = ["/openapi.json", "/docs", "/redoc"]


@pytest.mark.parametrize("require", [True, False])
def test_docs_need_a_key_only_when_asked(api, tmp_path, require):
    with api.threaded_app(tmp_path, api.ControlledModel(), api_keys=["s3cret"], docs_require_auth=require) as srv, \
            srv.client() as c:
        for path in DOCS:
            anonymous = c.get(path)
            if require:
                api.assert_error(anonymous, 401, "unauthorized")
                assert anonymous.headers["www-authenticate"] == "Bearer"
                assert c.get(path, headers={"X-API-Key": "wrong"}).status_code == 401
            else:
                assert anonymous.status_code == 200, path
            assert c.get(path, headers={"X-API-Key": "s3cret"}).status_code == 200
            assert c.get(path, headers={"Authorization": "Bearer s3cret"}).status_code == 200
        assert c.get("/healthz").status_code == 200  # probes never need a key
        assert c.get("/v1/scene-graphs").status_code == 401


def test_docs_stay_open_without_api_keys(api, tmp_path):
    with api.threaded_app(tmp_path, api.ControlledModel(), docs_require_auth=True) as srv, srv.client() as c:
        assert c.get("/openapi.json").status_code == 200
