"""The web viewer in headless Chromium: upload a scan, watch the graph arrive, click, query, screenshot."""

from __future__ import annotations

import functools
import http.server
import os
import shutil
import threading
from collections.abc import Iterator
from pathlib import Path
from urllib.parse import quote

import httpx
import pytest

from graphwrit3r.clients import GraphWriterClient
from graphwrit3r.clients.local_server import LocalServer, shared_test_server, write_demo_scan
from graphwrit3r.schemas import GenerateOptions, Relationship, SceneGraph, SceneObject

from .conftest import STATIC_DIR

SCREENSHOT_ENV = "GRAPHWRIT3R_SCREENSHOT_DIR"
# a random model's boxes have no scan under them: keep them all (no evidence filter)
OPTIONS = GenerateOptions(max_objects=4, max_relationships=4, max_new_tokens=400, temperature=1.0, seed=0,
                          min_evidence=None)


@pytest.fixture(scope="module")
def server() -> LocalServer:
    return shared_test_server()


@pytest.fixture(scope="module")
def scan(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_demo_scan(tmp_path_factory.mktemp("viewer") / "room.ply")


@pytest.fixture(scope="module")
def viewer_url(server: LocalServer) -> Iterator[str]:
    """The server's own /viewer/ when it mounts one; else the built files from a side server (CORS on)."""
    answer = httpx.get(f"{server.url}/viewer/", timeout=10)
    if answer.status_code == 200 and "viewer.js" in answer.text:
        yield f"{server.url}/viewer/"
        return
    if not (STATIC_DIR / "index.html").exists():
        pytest.skip("the viewer is not built (cd viewer && npm ci && npm run build)")
    handler = functools.partial(http.server.SimpleHTTPRequestHandler, directory=str(STATIC_DIR))
    handler.log_message = lambda *a, **k: None  # type: ignore[method-assign]
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{httpd.server_address[1]}/index.html?api={quote(server.url, safe='')}"
    finally:
        httpd.shutdown()
        httpd.server_close()


def _options_with_objects(server: LocalServer, scan: Path) -> GenerateOptions:
    """A seed for which the random test model writes at least one object for this scan."""
    with GraphWriterClient(server.url) as client:
        for seed in range(8):
            options = OPTIONS.model_copy(update={"seed": seed})
            if client.generate(scan, options=options).objects:
                return options
    pytest.fail("the random model produced no object in 8 seeds")


CANVAS_STATS_JS = """() => {
  const canvas = document.querySelector('#view canvas');
  const copy = document.createElement('canvas');
  copy.width = canvas.width; copy.height = canvas.height;
  const ctx = copy.getContext('2d');
  ctx.drawImage(canvas, 0, 0);
  const data = ctx.getImageData(0, 0, copy.width, copy.height).data;
  const colours = new Set();
  let lit = 0;
  const [r0, g0, b0] = [data[0], data[1], data[2]];
  for (let i = 0; i < data.length; i += 16) {
    colours.add((data[i] << 16) | (data[i + 1] << 8) | data[i + 2]);
    if (Math.abs(data[i] - r0) + Math.abs(data[i + 1] - g0) + Math.abs(data[i + 2] - b0) > 30) lit++;
  }
  return {width: copy.width, height: copy.height, colours: colours.size, lit};
}"""


def test_upload_stream_click_query_and_screenshot(browser, server: LocalServer, scan: Path, viewer_url: str,
                                                  tmp_path: Path) -> None:
    options = _options_with_objects(server, scan)
    sep = "&" if "?" in viewer_url else "?"
    page = browser.new_page(viewport={"width": 1280, "height": 800})
    errors: list[str] = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    page.goto(f"{viewer_url}{sep}options={quote(options.model_dump_json(exclude_defaults=True), safe='')}")
    page.wait_for_function("() => window.graphwrit3rViewer && window.graphwrit3rViewer.state.phase === 'idle'")

    page.set_input_files("#file", str(scan))
    page.wait_for_function(
        "() => ['done', 'error'].includes(window.graphwrit3rViewer.state.phase)", timeout=120_000
    )
    state = page.evaluate("() => window.graphwrit3rViewer.state")
    assert state["phase"] == "done", state.get("error")
    graph = state["graph"]
    n = len(graph["objects"])
    assert n >= 1
    # boxes in the 3D scene, one floating label and one list row per object
    assert page.evaluate("() => window.graphwrit3rViewer.view.boxCount()") == n
    assert page.locator("#labels .label").count() == n
    assert page.locator("#objects .object-item").count() == n
    assert "points" in page.locator("#preview-note").inner_text()  # the dropped PLY was drawn
    stats = page.evaluate(CANVAS_STATS_JS)
    assert stats["width"] > 100 and stats["colours"] > 10 and stats["lit"] > 500, stats

    # click an object in the list: its relationships are listed
    first = graph["objects"][0]
    page.locator(f'#objects .object-item[data-id="{first["id"]}"]').click()
    assert f'#{first["id"]}' in page.locator("#selected-title").inner_text()
    mine = [r for r in graph["relationships"] if first["id"] in (r["subject"], r["object"])]
    assert page.locator("#relationships li.relationship").count() == len(mine)

    # query by the first object's label: it is highlighted
    page.fill("#query-text", first["label"])
    page.click("#query button")
    page.wait_for_selector("#query-results li")
    assert page.locator(f'#labels .label.match[data-id="{first["id"]}"]').count() == 1

    shot = tmp_path / "viewer.png"
    page.screenshot(path=str(shot))
    assert shot.stat().st_size > 10_000
    if os.environ.get(SCREENSHOT_ENV):
        target = Path(os.environ[SCREENSHOT_ENV])
        target.mkdir(parents=True, exist_ok=True)
        shutil.copy(shot, target / "viewer.png")
    assert not errors, errors
    page.close()


def test_a_bad_scan_shows_the_server_error_code(browser, server: LocalServer, viewer_url: str,
                                                tmp_path: Path) -> None:
    bad = tmp_path / "broken.ply"
    bad.write_bytes(b"this is not a scan")
    page = browser.new_page()
    page.goto(viewer_url)
    page.wait_for_function("() => window.graphwrit3rViewer && window.graphwrit3rViewer.state.phase === 'idle'")
    page.set_input_files("#file", str(bad))
    page.wait_for_function("() => window.graphwrit3rViewer.state.phase === 'error'", timeout=60_000)
    error = page.evaluate("() => window.graphwrit3rViewer.state.error")
    # the same upload from Python gets the same code
    answer = httpx.post(f"{server.url}/v1/scene-graphs", files={"point_cloud": ("broken.ply", bad.read_bytes())})
    assert answer.status_code >= 400
    assert error["code"] == answer.json()["error"]["code"]
    assert error["code"] in page.locator("#status").inner_text()
    page.close()


def test_open_a_stored_graph_by_hash_and_click_a_label(browser, server: LocalServer, viewer_url: str) -> None:
    graph = SceneGraph(
        objects=[
            SceneObject(id=0, label="floor", center=(2, 1.5, 0), size=(4, 3, 0.05), yaw=0.0),
            SceneObject(id=1, label="table", center=(1.6, 1.4, 0.375), size=(1.2, 0.8, 0.75), yaw=0.3),
            SceneObject(id=2, label="chair", center=(2.85, 1.35, 0.45), size=(0.5, 0.5, 0.9), yaw=-0.5),
        ],
        relationships=[
            Relationship(subject=1, predicate="standing on", object=0),
            Relationship(subject=2, predicate="standing on", object=0),
            Relationship(subject=2, predicate="close by", object=1),
        ],
    )
    with GraphWriterClient(server.url) as client:
        graph_id = client.import_graph(graph).id
    page = browser.new_page(viewport={"width": 1200, "height": 800})
    page.goto(f"{viewer_url}#graph={graph_id}")
    page.wait_for_function("() => window.graphwrit3rViewer.state.phase === 'done'", timeout=30_000)
    labels = page.locator("#labels .label")
    assert labels.count() == 3
    assert all(labels.nth(i).is_visible() for i in range(3))  # framed: every box label is on screen
    page.locator('#labels .label[data-id="2"]').click()
    rows = page.locator("#relationships li.relationship").all_inner_texts()
    assert sorted(rows) == ["chair #2 close by table #1", "chair #2 standing on floor #0"]
    assert page.locator('#labels .label.selected[data-id="2"]').count() == 1
    page.close()


def test_weakly_grounded_objects_are_faded_and_marked(browser, server: LocalServer, viewer_url: str) -> None:
    graph = SceneGraph(objects=[
        SceneObject(id=0, label="table", center=(1.6, 1.4, 0.375), size=(1.2, 0.8, 0.75), yaw=0.0, evidence=0.9),
        SceneObject(id=1, label="lamp", center=(1.6, 1.4, 1.0), size=(0.3, 0.3, 0.5), yaw=0.0, evidence=0.15),
        SceneObject(id=2, label="chair", center=(2.8, 1.3, 0.45), size=(0.5, 0.5, 0.9), yaw=0.0),  # not scored
    ])
    with GraphWriterClient(server.url) as client:
        graph_id = client.import_graph(graph).id
    page = browser.new_page(viewport={"width": 1200, "height": 800})
    page.goto(f"{viewer_url}#graph={graph_id}")
    page.wait_for_function("() => window.graphwrit3rViewer.state.phase === 'done'", timeout=30_000)
    weak = page.locator("#labels .label.weak")
    assert weak.count() == 1 and weak.get_attribute("data-id") == "1"
    assert weak.get_attribute("title") == "evidence 0.15 (weak)" and weak.inner_text().endswith("?")
    assert page.locator('#labels .label[data-id="0"]').get_attribute("title") == "evidence 0.90"
    assert page.locator('#labels .label[data-id="2"]').get_attribute("title") == ""
    assert page.locator("li.object-item.weak").count() == 1
    page.close()
