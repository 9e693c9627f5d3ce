"""The dataset-wide index (ringcap.qa.dataset): every bout x camera set under results/, whichever sheet produced it,
with its QA verdict and reasons or the failure its logs give; usable hours; frames from the dataset's tables."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from ringcap.export import partition_path
from ringcap.io import tables
from ringcap.io.keypoints2d import Keypoints2D
from ringcap.qa.dataset import collect_index_rows, verdict, write_dataset_index

FPS = 30.0


def _qa(results: Path, bout: str, camset: str, n_frames: int, status: str | None = None,
        reasons: tuple[str, ...] = ()) -> None:
    """A QA metrics.json as the qa rule writes it (ingest frames and fps), with a verdict when ``status`` is given."""
    metrics = {"bout": bout, "camset": camset, "stages": {"ingest": {"n_frames": n_frames, "fps": FPS, "seconds": 1.0}}}
    if status is not None:
        metrics["verdict"] = {"status": status, "reasons": list(reasons)}
    path = results / "qa" / bout / camset / "metrics.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(metrics))


def _failed_log(logs: Path, rule: str, bout: str, message: str) -> None:
    path = logs / rule / f"{bout}.log"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(f"2026-12-18 00:00:00,000 ERROR ringcap: StageError: bout {bout!r}: {message}\n")


def _keypoints_partition(results: Path, bout: str, camset: str, n_frames: int) -> None:
    """A keypoints2d dataset table of two detections per frame over ``n_frames`` frames."""
    frame = np.repeat(np.arange(n_frames), 2)
    n = len(frame)
    kp = Keypoints2D(frame, np.array(["cam01", "cam02"] * n_frames), np.zeros(n), np.zeros((n, 17, 2)),
                     np.ones((n, 17)), np.zeros((n, 4)))
    tables.write(kp.to_table(), partition_path(results / "dataset", "keypoints2d", bout, camset), "keypoints2d",
                 {"bout": bout, "camset": camset, "cameras": ["cam01", "cam02"], "fps": FPS})


def test_two_runs_with_different_sheets_leave_an_index_of_both(tmp_path: Path) -> None:
    results, logs = tmp_path / "results", tmp_path / "logs"
    # Run 1 (sheet one.tsv): bout a is fine, bout f fails at ingest.
    _qa(results, "a", "all", 90)
    _failed_log(logs, "ingest", "f", "camera 'cam02' video is truncated")
    write_dataset_index([("a", "all"), ("f", "all")], results, logs, sheet="one.tsv")
    # Run 2 (sheet two.tsv) lists other bouts only: c is fine, d gets a warn verdict.
    _qa(results, "c", "all", 60)
    _qa(results, "d", "all", 30, "warn", ("cam03: mean keypoint confidence 0.16",))
    manifest = write_dataset_index([("c", "all"), ("d", "all")], results, logs, sheet="two.tsv")

    entries = {e["bout"]: e for e in manifest["bouts"]}
    assert sorted(entries) == ["a", "c", "d", "f"]
    assert {b: (e["sheet"], e["status"]) for b, e in entries.items()} == {
        "a": ("one.tsv", "ok"), "c": ("two.tsv", "ok"), "d": ("two.tsv", "warn"), "f": ("one.tsv", "failed")}
    assert entries["f"]["reason"].startswith("ingest: StageError") and "truncated" in entries["f"]["reason"]
    assert entries["d"]["reasons"] == ["cam03: mean keypoint confidence 0.16"]
    assert manifest["sheets"] == ["one.tsv", "two.tsv"]
    assert (manifest["ok"], manifest["warn"], manifest["fail"], manifest["failed"]) == (2, 1, 0, 1)
    assert manifest["frames"] == 90 + 60 + 30
    assert manifest["usable_hours"] == {"ok": round(150 / FPS / 3600, 6), "ok_warn": round(180 / FPS / 3600, 6)}

    page = (results / "dataset" / "index.html").read_text()
    for bout in ("a", "c", "d", "f"):
        assert f">{bout}<" in page
    assert "<li>cam03: mean keypoint confidence 0.16</li>" in page and "truncated" in page
    assert page.count("<tr data-status='failed'>") == 1 and "data-status='warn' checked" in page  # status filters
    card = (results / "dataset" / "README.md").read_text()
    assert "| f | all | one.tsv | failed | ingest: StageError" in card and "| d | all | two.tsv | warn |" in card
    assert f"**Usable hours:** {150 / FPS / 3600:.4f} (verdict ok), {180 / FPS / 3600:.4f} (ok or warn)" in card

    # A third run whose logs no longer hold f's error keeps f listed, with the reason the index had.
    (logs / "ingest" / "f.log").unlink()
    manifest = write_dataset_index([("c", "all")], results, logs, sheet="two.tsv")
    entries = {e["bout"]: e for e in manifest["bouts"]}
    assert entries["f"]["status"] == "failed" and "truncated" in entries["f"]["reason"]
    assert entries["a"]["sheet"] == "one.tsv"


def test_a_bout_without_videos_counts_its_tables_frames(tmp_path: Path) -> None:
    results, logs = tmp_path / "results", tmp_path / "logs"
    _qa(results, "kp", "all", 0)  # imported keypoints, no videos: the ingest probed no frames
    _keypoints_partition(results, "kp", "all", 301)
    manifest = write_dataset_index([("kp", "all")], results, logs, sheet="kp.tsv")
    assert manifest["frames"] == 301 and manifest["bouts"][0]["frames"] == 301
    assert manifest["hours"] == round(301 / FPS / 3600, 6) and manifest["bouts"][0]["tables"] == {"keypoints2d": 602}
    card = (results / "dataset" / "README.md").read_text()
    assert f"**Totals:** 301 frames, {301 / FPS / 3600:.4f} hours" in card
    assert "| kp | all | kp.tsv | ok | - | 301 |" in card


def test_verdicts_fail_and_failed_exports_are_not_usable(tmp_path: Path) -> None:
    results, logs = tmp_path / "results", tmp_path / "logs"
    _qa(results, "bad", "all", 30, "fail", ("cam01: no person detected in 98 % of frames",))
    _qa(results, "lost", "all", 30)
    log = logs / "dataset" / "lost" / "all" / "joints3d.log"
    log.parent.mkdir(parents=True)
    log.write_text("x ERROR ringcap: StageError: bout 'lost': disk full\n")
    rows = {r.bout: r for r in collect_index_rows([("bad", "all"), ("lost", "all")], results, logs)}
    assert rows["bad"].status == "fail" and rows["bad"].reasons == ("cam01: no person detected in 98 % of frames",)
    assert rows["lost"].status == "failed" and rows["lost"].reason.startswith("dataset: StageError")
    assert rows["lost"].page is not None  # its QA page stays linked
    manifest = write_dataset_index([("bad", "all"), ("lost", "all")], results, logs)
    assert manifest["usable_hours"] == {"ok": 0.0, "ok_warn": 0.0} and manifest["hours"] == round(30 / FPS / 3600, 6)


@pytest.mark.parametrize("metrics, expected", [
    ({}, ("ok", ())),
    ({"verdict": {"status": "warn", "reasons": ["r1", "r2"]}}, ("warn", ("r1", "r2"))),
    ({"verdict": {"status": "fail"}}, ("fail", ())),
    ({"verdict": {"status": "odd", "reasons": ["r"]}}, ("warn", ("unknown QA verdict 'odd'", "r"))),
])
def test_verdict_of_metrics(metrics, expected) -> None:
    assert verdict(metrics) == expected


@pytest.mark.slow
def test_workflow_runs_with_two_sheets_keep_both_in_the_index(tmp_path: Path) -> None:
    """Two snakemake runs with different sheets (ingest + QA only bouts, so it is quick): the index of the second
    lists the first sheet's bouts too, its failed bout with the reason its logs give."""
    from conftest import run_snakemake
    from support import write_config, write_sheet, write_tiny_bout

    first = [write_tiny_bout(tmp_path, "one_ok", n_frames=4), write_tiny_bout(tmp_path, "one_bad", n_frames=4)]
    (tmp_path / "one_bad" / "videos" / "cam02.mp4").unlink()
    write_sheet(tmp_path / "one.tsv", first)
    write_config(tmp_path / "config.yaml", tmp_path / "one.tsv")
    run_snakemake(tmp_path, "--keep-going", check=False)
    write_sheet(tmp_path / "two.tsv", [write_tiny_bout(tmp_path, "two_ok", n_frames=5)])
    write_config(tmp_path / "config.yaml", tmp_path / "two.tsv")
    run_snakemake(tmp_path)

    dataset = tmp_path / "results" / "dataset"
    entries = {e["bout"]: e for e in json.loads((dataset / "manifest.json").read_text())["bouts"]}
    sheets = {b: Path(e["sheet"]).name for b, e in entries.items()}
    assert sheets == {"one_ok": "one.tsv", "one_bad": "one.tsv", "two_ok": "two.tsv"}
    assert entries["one_ok"]["status"] in ("ok", "warn") and entries["two_ok"]["status"] in ("ok", "warn")
    assert entries["one_bad"]["status"] == "failed" and entries["one_bad"]["reason"].startswith("ingest")
    assert "cam02" in entries["one_bad"]["reason"]
    assert (entries["one_ok"]["frames"], entries["two_ok"]["frames"]) == (4, 5)
    page = (dataset / "index.html").read_text()
    assert all(f">{b}<" in page for b in entries) and page.count("<tr data-status='failed'>") == 1


def test_status_filters_hide_and_show_rows_in_a_browser(tmp_path: Path) -> None:
    """The index page's status checkboxes hide the rows of a status and show them again (headless Chromium)."""
    pytest.importorskip("playwright.sync_api")
    import test_browser

    if not Path(test_browser.CHROMIUM).is_file():
        pytest.skip("Debian's chromium is not installed")
    from ringcap.qa.pages import IndexRow, render_dataset_index

    rows = [IndexRow("a", "all", "ok", "", None, {}), IndexRow("b", "all", "warn", "r", None, {}, reasons=("r",)),
            IndexRow("c", "all", "fail", "x", None, {}, reasons=("x",)),
            IndexRow("d", "all", "failed", "ingest: broken", None, {}, reasons=("ingest: broken",))]
    path = tmp_path / "index.html"
    path.write_text(render_dataset_index(rows, {"frames": 3}), encoding="utf-8")
    with test_browser.playwright.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=test_browser.CHROMIUM, args=test_browser.ARGS)
        page, problems = test_browser.open_page(browser, path)

        def visible() -> list[str]:
            return [t for t in page.locator("#bouts tbody tr:visible td:first-child").all_inner_texts()]

        assert visible() == ["a", "b", "c", "d"]
        page.locator(".filters input[data-status='failed']").uncheck()
        page.locator(".filters input[data-status='fail']").uncheck()
        assert visible() == ["a", "b"]
        page.locator(".filters input[data-status='failed']").check()
        assert visible() == ["a", "b", "d"]
        assert problems == [], problems
        browser.close()


def test_a_failed_bout_names_the_upstream_cause_first(tmp_path: Path) -> None:
    # The 2D checks logged why association then found no one: the index gives the 2D reason, not the consequence
    # (alphabetically "associate" would come first).
    from ringcap.qa.dataset import failure_reason

    logs = tmp_path / "logs"
    for rule, message in (("associate", "expected 2 persons but only 0 were seen by two or more cameras"),
                          ("checks_2d", "cam01: mean keypoint confidence 0.11")):
        path = logs / rule / "real" / "all.log"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(f"2026-12-18 00:00:00,000 ERROR ringcap: QAFail: bout 'real': {message}\n")
    assert failure_reason(logs, "real", "all") == "checks_2d: QAFail: bout 'real': cam01: mean keypoint confidence 0.11"
    _failed_log(logs, "ingest", "real", "camera 'cam02': video is truncated")
    assert failure_reason(logs, "real", "all").startswith("ingest: StageError")  # the first stage's error wins
