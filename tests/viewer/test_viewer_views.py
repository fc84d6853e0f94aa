"""What a person sees in the viewer (headless Chromium): the scan of a stored graph, a framed scene,
tidy labels, every export downloading, the API key sent, a phone-width layout, keyboard selection."""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path

import pytest

from graphwrit3r.clients import GraphWriterClient
from graphwrit3r.clients.local_server import LocalServer, shared_test_server, write_demo_scan
from graphwrit3r.schemas import GenerateOptions, SceneGraph, SceneObject

from .test_viewer_browser import CANVAS_STATS_JS, viewer_url  # noqa: F401  (a fixture)

OPTIONS = GenerateOptions(max_objects=3, max_relationships=2, max_new_tokens=200, seed=0, min_evidence=None)
EXPORT_CHECKS = {
    "json": lambda data: SceneGraph.model_validate_json(data),
    "glb": lambda data: data[:4] == b"glTF" or pytest.fail("not a GLB"),
    "graphml": lambda data: data.startswith(b"<?xml") or pytest.fail("not GraphML"),
    "3dssg": lambda data: {json.loads(zipfile.ZipFile(io.BytesIO(data)).read(name)) and name
                           for name in ("objects.json", "relationships.json")},
    "spark-dsg": lambda data: json.loads(data),
}


@pytest.fixture(scope="module")
def server() -> LocalServer:
    return shared_test_server()


@pytest.fixture(scope="module")
def inferred_id(server: LocalServer, tmp_path_factory: pytest.TempPathFactory) -> str:
    """A graph inferred from an uploaded scan, so the server keeps its preview."""
    scan = write_demo_scan(tmp_path_factory.mktemp("views") / "room.ply")
    with GraphWriterClient(server.url) as client:
        return client.generate(scan, options=OPTIONS).id


def _room(n: int) -> SceneGraph:
    """``n`` boxes in a 6 x 4 m room, packed so that their labels would collide."""
    objects = [SceneObject(id=0, label="floor", center=(3, 2, 0), size=(6, 4, 0.05), yaw=0.0)]
    for i in range(1, n):
        x, y = 0.5 + (i % 8) * 0.7, 0.5 + (i // 8) * 0.6
        objects.append(SceneObject(id=i, label=f"object number {i}", center=(x, y, 0.4), size=(0.4, 0.4, 0.8), yaw=0.2))
    return SceneGraph(objects=objects, relationships=[])


@pytest.fixture(scope="module")
def crowded_id(server: LocalServer) -> str:
    with GraphWriterClient(server.url) as client:
        return client.import_graph(_room(40)).id


def _open(browser, viewer_url: str, graph_id: str, width: int = 1280, height: int = 800):  # noqa: F811
    page = browser.new_page(viewport={"width": width, "height": height}, accept_downloads=True)
    errors: list[str] = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    page.goto(f"{viewer_url}#graph={graph_id}")
    page.wait_for_function("() => window.graphwrit3rViewer.state.phase === 'done'", timeout=60_000)
    return page, errors


def test_a_stored_graph_link_shows_the_scan(browser, viewer_url: str, inferred_id: str) -> None:  # noqa: F811
    page, errors = _open(browser, viewer_url, inferred_id)
    page.wait_for_function("() => window.graphwrit3rViewer.view.cloudPointCount() > 0", timeout=30_000)
    assert page.evaluate("() => window.graphwrit3rViewer.view.cloudPointCount()") > 1000
    assert "server preview" in page.locator("#preview-note").inner_text()
    stats = page.evaluate(CANVAS_STATS_JS)
    assert stats["colours"] > 50 and stats["lit"] > 2000, stats  # points on screen, not an empty grid
    assert not errors, errors
    page.close()


@pytest.mark.parametrize(("width", "height"), [(1280, 800), (390, 844)])
def test_the_camera_frames_every_box(browser, viewer_url: str, crowded_id: str, width: int, height: int) -> None:  # noqa: F811
    page, errors = _open(browser, viewer_url, crowded_id, width, height)
    boxes = page.evaluate("() => window.graphwrit3rViewer.view.projectedBoxes()")
    assert len(boxes) == 40
    corners = [c for box in boxes.values() for c in box]
    assert all(-1 <= x <= 1 and -1 <= y <= 1 and -1 < z < 1 for x, y, z in corners), "a box corner is off screen"
    spread = max(x for x, _, _ in corners) - min(x for x, _, _ in corners)
    assert spread > 0.8  # framed, not a speck in the middle
    assert not errors, errors
    page.close()


VISIBLE_LABEL_RECTS_JS = """() => [...document.querySelectorAll('#labels .label')]
  .filter((l) => l.style.display !== 'none' && l.style.visibility !== 'hidden')
  .map((l) => { const r = l.getBoundingClientRect(); return [r.left, r.top, r.right, r.bottom]; })"""


def test_crowded_labels_do_not_pile_up_and_the_toggle_shows_all(browser, viewer_url: str, crowded_id: str) -> None:  # noqa: F811
    page, _ = _open(browser, viewer_url, crowded_id)
    page.wait_for_timeout(200)
    rects = page.evaluate(VISIBLE_LABEL_RECTS_JS)
    assert 3 <= len(rects) < 40
    overlaps = [(a, b) for i, a in enumerate(rects) for b in rects[i + 1:]
                if a[0] < b[2] - 1 and b[0] < a[2] - 1 and a[1] < b[3] - 1 and b[1] < a[3] - 1]
    assert not overlaps
    page.locator('#objects .object-item[data-id="17"]').hover()  # a hovered row's label always shows
    page.wait_for_timeout(100)
    assert page.locator('#labels .label[data-id="17"]').is_visible()
    page.check("#labels-all")
    page.wait_for_timeout(200)
    assert len(page.evaluate(VISIBLE_LABEL_RECTS_JS)) == 40
    page.close()


def test_each_export_downloads(browser, viewer_url: str, inferred_id: str) -> None:  # noqa: F811
    page, errors = _open(browser, viewer_url, inferred_id)
    assert page.locator("#exports button").count() == len(EXPORT_CHECKS)
    for format_name, check in EXPORT_CHECKS.items():
        with page.expect_download() as info:
            page.click(f'#exports button[data-format="{format_name}"]')
        download = info.value
        assert download.suggested_filename.startswith(inferred_id)
        data = Path(download.path()).read_bytes()
        assert data and check(data) is not False, format_name
    assert not errors, errors
    page.close()


def test_the_api_key_is_kept_for_the_tab_and_sent(browser, viewer_url: str, inferred_id: str) -> None:  # noqa: F811
    page, _ = _open(browser, viewer_url, inferred_id)
    page.click("#settings summary")
    page.fill("#api-key", "secret-key")
    page.press("#api-key", "Enter")
    page.dispatch_event("#api-key", "change")
    assert page.evaluate("() => sessionStorage.getItem('graphwrit3r.apiKey')") == "secret-key"
    assert "secret-key" not in page.url
    with page.expect_request(lambda r: "/query" in r.url) as info:
        page.fill("#query-text", "chair")
        page.click("#query button")
    assert info.value.headers.get("x-api-key") == "secret-key"
    page.reload()
    page.wait_for_function("() => window.graphwrit3rViewer.state.phase === 'done'", timeout=60_000)
    assert page.input_value("#api-key") == "secret-key"  # the same tab keeps it
    page.close()


def test_phone_width_layout_and_keyboard(browser, viewer_url: str, crowded_id: str) -> None:  # noqa: F811
    page, _ = _open(browser, viewer_url, crowded_id, 390, 844)
    panel = page.locator("#panel").bounding_box()
    view = page.locator("#view").bounding_box()
    assert panel["height"] <= 0.5 * 844 and panel["width"] <= 390
    assert view["height"] >= 0.45 * 844 and view["width"] >= 380
    page.keyboard.press("Tab")
    assert page.evaluate("() => document.activeElement.id") == "file"  # the file picker is first in tab order
    assert page.evaluate("() => getComputedStyle(document.activeElement.closest('.file-button')).outlineStyle") != "none"
    page.focus('#objects .object-item[data-id="5"]')
    page.keyboard.press("Enter")
    assert "#5" in page.locator("#selected-title").inner_text()
    assert page.locator('#labels .label.selected[data-id="5"]').count() == 1
    page.fill("#object-filter", "number 3")
    visible = page.locator("#objects .object-item:visible").all_inner_texts()
    assert visible and all("number 3" in row for row in visible)
    page.close()
