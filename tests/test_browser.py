"""QA pages in headless Chromium (Debian's ``chromium`` driven by PyPI ``playwright``): no console errors, the
page and the 3D canvas drawn, the viewer plays and seeks, the dataset index sorts on a header click; and, end to
end, the workflow's QA page and ``snakemake --report``."""

from __future__ import annotations

import base64
import json
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest

from ringcap.qa.pages import IndexRow, render_dataset_index
from ringcap.qa.palette import hex_to_bgr, person_hex
from ringcap.qa.check_settings import CheckSettings
from ringcap.qa.settings import QASettings
from support import tiny_rig, write_config, write_sheet, write_tiny_bout
from conftest import run_snakemake
from test_qa_pages import build_page, scene_keypoints, write_qa_bout

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
playwright = pytest.importorskip("playwright.sync_api")
pytestmark = pytest.mark.skipif(not Path(CHROMIUM).is_file(), reason="Debian's chromium is not installed")
ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
        "--no-first-run"]

CANVAS_STATS = """() => {
  const c = document.querySelector('.ringcap-viewer canvas');
  const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
  const want = %s; let other = 0; const near = want.map(() => 0);
  for (let i = 0; i < d.length; i += 4) {
    if (Math.abs(d[i] - 0x1c) + Math.abs(d[i + 1] - 0x1d) + Math.abs(d[i + 2] - 0x22) > 30) other++;
    want.forEach((w, k) => {
      if (Math.abs(d[i] - w[0]) + Math.abs(d[i + 1] - w[1]) + Math.abs(d[i + 2] - w[2]) < 40) near[k]++; });
  }
  return {other: other, near: near};
}"""


@pytest.fixture(scope="module")
def browser():
    with playwright.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield b
        b.close()


def open_page(browser, path: Path):
    """-> (page, problems): console errors and uncaught exceptions collected while it loads and runs."""
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    problems: list[str] = []
    page.on("console", lambda m: problems.append(f"console {m.type}: {m.text}") if m.type == "error" else None)
    page.on("pageerror", lambda e: problems.append(f"page error: {e}"))
    page.on("requestfailed", lambda r: problems.append(f"request failed: {r.url}"))
    page.goto(path.resolve().as_uri())
    page.wait_for_load_state("load")
    return page, problems


def person_rgb(pid: int) -> list[int]:
    return list(hex_to_bgr(person_hex(pid))[::-1])


def check_screenshot(page, path: Path, min_drawn: float = 0.05) -> np.ndarray:
    page.screenshot(path=str(path), full_page=True)
    image = cv2.imread(str(path))
    assert image is not None and image.shape[0] >= 900
    drawn = (image < 240).any(axis=-1).mean()
    assert min_drawn < drawn < 0.9, drawn  # drawn, and not one solid colour
    return image


def test_bout_page_draws_plays_and_seeks_without_errors(browser, tmp_path: Path) -> None:
    inputs = write_qa_bout(tmp_path / "bout", n_frames=30, videos=True)
    _, html = build_page(inputs, QASettings(overlay_frames=3))
    page_path = tmp_path / "index.html"
    page_path.write_text(html, encoding="utf-8")
    page, problems = open_page(browser, page_path)
    check_screenshot(page, tmp_path / "bout_page.png")
    page.locator(".ringcap-viewer").screenshot(path=str(tmp_path / "viewer.png"))
    stats = page.evaluate(CANVAS_STATS % json.dumps([person_rgb(0), person_rgb(1)]))
    assert stats["other"] > 2000, stats  # floor grid, axes, skeletons
    assert min(stats["near"]) > 50, stats  # both persons drawn in their colours
    label = page.locator(".ringcap-viewer .frame-label")
    assert label.inner_text().startswith("frame 0 ")
    page.locator(".ringcap-viewer button.play").click()
    page.wait_for_function("() => !document.querySelector('.frame-label').textContent.startsWith('frame 0 ')",
                           timeout=5000)
    page.locator(".ringcap-viewer button.play").click()  # pause
    row = page.locator("#flags tbody tr").last
    first = row.get_attribute("data-frame")
    row.click()
    assert label.inner_text().startswith(f"frame {first} ")
    canvas = page.locator(".ringcap-viewer canvas")
    page.wait_for_timeout(800)  # the row click scrolls the viewer into view smoothly
    box = canvas.bounding_box()
    before = canvas.evaluate("c => c.toDataURL()")
    page.mouse.move(box["x"] + 200, box["y"] + 200)
    page.mouse.down()
    page.mouse.move(box["x"] + 420, box["y"] + 260, steps=5)
    page.mouse.up()
    assert canvas.evaluate("c => c.toDataURL()") != before  # orbiting redraws from another angle
    images = page.locator("section:has(h2:text('Frames with reprojected skeletons')) img")
    assert images.count() == 9 and all(images.nth(i).evaluate("i => i.naturalWidth") == 320 for i in range(9))
    assert problems == [], problems


SECTIONS = ("Frame scrubber", "Over time", "Cameras", "Stage metrics", "Flagged frames")


def test_bout_page_sections_verdict_and_scrubber(browser, tmp_path: Path) -> None:
    """Screenshots of the verdict and each new section (tmp_path/*.png); the scrubber plays, seeks from a flagged
    row and from a verdict reason's frame link, and shows other frames as it moves."""
    inputs = write_qa_bout(tmp_path / "bout", n_frames=60, videos=True)
    strict = QASettings(overlay_frames=2, checks=CheckSettings(views_per_joint_warn=3.5, filled_share_warn=0.01))
    metrics, html = build_page(inputs, strict, {"track": {"idf1": 0.9, "per_camera": {
        "cam01": {"idf1": 0.9, "id_switches": 1}, "cam02": {"idf1": 0.8, "id_switches": 0}}}})
    assert metrics["verdict"]["status"] == "warn"
    page_path = tmp_path / "index.html"
    page_path.write_text(html, encoding="utf-8")
    page, problems = open_page(browser, page_path)
    check_screenshot(page, tmp_path / "sections_page.png")
    verdict = page.locator("#verdict")
    assert "Verdict: warn" in verdict.inner_text() and verdict.locator("li").count() == len(
        metrics["verdict"]["reasons"])
    verdict.screenshot(path=str(tmp_path / "verdict.png"))
    for title in SECTIONS:
        section = page.locator(f"section:has(h2:text('{title}'))")
        assert section.count() == 1, title
        section.screenshot(path=str(tmp_path / f"section_{title.replace(' ', '_')}.png"))
    # per-camera figures are a table, not a printed dict
    metrics_card = page.locator("section:has(h2:text('Stage metrics'))")
    assert "{" not in metrics_card.inner_text()
    assert metrics_card.locator("table").nth(1).locator("tbody tr").count() == 2  # cam01, cam02
    assert page.locator("section:has(h2:text('Over time')) svg.timeseries").count() >= 4

    scrubber = page.locator("#scrubber")
    label, img = scrubber.locator(".scrub-label"), scrubber.locator("img").first
    assert label.inner_text().startswith("frame 0 ")
    first_src = img.get_attribute("src")
    scrubber.locator("button.play").click()
    page.wait_for_function("() => !document.querySelector('#scrubber .scrub-label').textContent"
                           ".startsWith('frame 0 ')", timeout=5000)
    scrubber.locator("button.play").click()  # pause
    assert img.get_attribute("src") != first_src  # the frames move
    scrubber.locator("input[type=range]").fill("3")
    assert label.inner_text().startswith("frame 18 ")
    row = page.locator("#flags tbody tr").first
    row.click()
    target = int(row.get_attribute("data-frame"))
    shown = int(label.inner_text().split()[1])
    assert abs(shown - target) <= 3  # nearest kept frame (every 6th)
    link = page.locator("#verdict a.seek").first
    link.click()
    shown = int(label.inner_text().split()[1])
    assert abs(shown - int(link.get_attribute("data-frame"))) <= 3
    scrubber.screenshot(path=str(tmp_path / "scrubber_seeked.png"))
    assert problems == [], problems


def test_dataset_index_sorts_on_a_header_click(browser, tmp_path: Path) -> None:
    def row(bout: str, mpjpe: float | None, status: str = "ok") -> IndexRow:
        metrics = {"triangulate": {"mpjpe_mm": mpjpe}} if mpjpe is not None else {}
        return IndexRow(bout, "all", status, "" if status == "ok" else "ingest: broken", None, metrics)

    rows = [row("b", 30.0), row("a", 8.5), row("d", None, "failed"), row("c", 100.0)]
    path = tmp_path / "index.html"
    path.write_text(render_dataset_index(rows, {"frames": 90, "ok": 3, "failed": 1}), encoding="utf-8")
    page, problems = open_page(browser, path)
    check_screenshot(page, tmp_path / "index.png", min_drawn=0.03)

    def first_column() -> list[str]:
        return page.locator("#bouts tbody tr td:first-child").all_inner_texts()

    assert first_column() == ["b", "a", "d", "c"]
    header = page.locator("#bouts th", has_text="triangulate mpjpe_mm")
    header.click()
    assert first_column() == ["a", "b", "c", "d"]  # numeric, not lexical (100 after 30); blank last
    header.click()
    assert first_column() == ["c", "b", "a", "d"]
    page.locator("#bouts th", has_text="bout").first.click()
    assert first_column() == ["a", "b", "c", "d"]
    assert problems == [], problems


def write_keypoint_bout(root: Path, n_frames: int = 24) -> dict[str, str]:
    """A tiny bout with videos and imported COCO-17 keypoint JSON (so the 3D stages run); returns its sheet row."""
    rig = tiny_rig(3)
    row = write_tiny_bout(root, "tiny", n_frames=n_frames, rig=rig)
    kp, _ = scene_keypoints(rig, n_frames)
    (root / "tiny" / "kp").mkdir()
    for cam in rig.names:
        sel = kp.for_camera(cam)
        records = [{"frame": int(f), "score": 0.9,
                    "keypoints": [float(v) for (x, y), c in zip(sel.xy[i], sel.confidence[i]) for v in (x, y, c)]}
                   for i, f in enumerate(sel.frame)]
        (root / "tiny" / "kp" / f"{cam}.json").write_text(json.dumps(records))
    row.update(source2d="keypoints", keypoints=f"{root}/tiny/kp/{{camera}}.json", keypoints_format="coco17")
    return row


@pytest.mark.slow
def test_workflow_qa_page_in_browser_and_snakemake_report(browser, tmp_path: Path) -> None:
    write_sheet(tmp_path / "bouts.tsv", [write_keypoint_bout(tmp_path)])
    write_config(tmp_path / "config.yaml", tmp_path / "bouts.tsv")
    run_snakemake(tmp_path)
    qa_page = tmp_path / "results" / "qa" / "tiny" / "all" / "index.html"
    page, problems = open_page(browser, qa_page)
    check_screenshot(page, tmp_path / "workflow_page.png")
    assert page.locator("h2", has_text="Frames with reprojected skeletons").count() == 1
    assert page.evaluate(CANVAS_STATS % "[]")["other"] > 2000
    assert page.locator("#flags").count() == 1 and page.locator("svg.heatmap").count() >= 6
    assert problems == [], problems
    index, problems = open_page(browser, tmp_path / "results" / "dataset" / "index.html")
    assert index.locator("#bouts tbody tr").count() == 1 and problems == [], problems
    index.locator("#bouts a").first.click()
    assert index.url.endswith("results/qa/tiny/all/index.html")

    run_snakemake(tmp_path, "--report", str(tmp_path / "report.html"))
    report = (tmp_path / "report.html").read_text(encoding="utf-8")
    assert base64.b64encode(qa_page.read_bytes()).decode() in report  # the QA page itself is attached
    assert "QA page" in report and "metrics.json" in report
    page, _ = open_page(browser, tmp_path / "report.html")
    page.get_by_text("Results").first.click()
    page.get_by_text("tiny").first.click()
    assert page.get_by_text("QA page").count() >= 1
