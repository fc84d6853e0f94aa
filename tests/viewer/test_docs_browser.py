"""/docs (Swagger UI) and /redoc render in headless Chromium with every request off the server blocked."""

from __future__ import annotations

import pytest

from graphwrit3r.clients.local_server import ThreadedServer
from graphwrit3r.server.app import create_app
from graphwrit3r.server.settings import ServerSettings


def _no_model(_settings):
    raise RuntimeError("no model in this test: only the documents are served")


@pytest.fixture(scope="module")
def server_url(tmp_path_factory):
    app = create_app(ServerSettings(data_dir=tmp_path_factory.mktemp("docs")), model_loader=_no_model)
    with ThreadedServer(app, ready_path="/healthz", timeout=120) as srv:
        yield srv.url


@pytest.fixture()
def offline_page(browser, server_url):
    """A page that can reach only the server; what it tried to fetch elsewhere is in ``page.blocked``."""
    page = browser.new_page()
    blocked: list[str] = []

    def route(request_route):
        url = request_route.request.url
        if url.startswith(server_url) or url.startswith("data:") or url.startswith("blob:"):
            request_route.continue_()
        else:
            blocked.append(url)
            request_route.abort()

    page.route("**/*", route)
    page.blocked = blocked  # type: ignore[attr-defined]
    try:
        yield page
    finally:
        page.close()


def test_swagger_ui_renders_every_operation_offline(offline_page, server_url):
    offline_page.goto(f"{server_url}/docs", wait_until="load")
    offline_page.wait_for_selector(".opblock", timeout=60_000)
    summaries = offline_page.locator(".opblock-summary-path").all_inner_texts()
    assert "/v1/scene-graphs" in [s.replace("\u200b", "") for s in summaries]
    assert offline_page.locator(".opblock").count() >= 13
    assert offline_page.blocked == []  # type: ignore[attr-defined]


def test_redoc_renders_offline(offline_page, server_url):
    offline_page.goto(f"{server_url}/redoc", wait_until="load")
    offline_page.wait_for_selector("h1", timeout=60_000)
    assert "GraphWrit3R" in offline_page.locator("h1").first.inner_text()
    offline_page.locator("h2", has_text="The process is alive").first.wait_for(timeout=60_000)
    menu = offline_page.locator("[role=menu], .menu-content").first.inner_text().lower()
    assert "scene graphs" in menu and "jobs" in menu
    # ReDoc's "API docs by Redocly" footer logo is its one remote asset; the page renders without it
    assert [u for u in offline_page.blocked if not u.startswith("https://cdn.redoc.ly/")] == []  # type: ignore[attr-defined]
