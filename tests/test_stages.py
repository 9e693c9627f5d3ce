"""The workflow's stage table (workflow/rules/stages.py): which metrics and benchmark files QA gets per bout."""

import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "workflow" / "rules"))

from stages import SOURCE_RULES, STAGE_BY_NAME, STAGES  # noqa: E402

CAMERAS = ("cam01", "cam02")
CONFIG = {"physics_camsets": ["all"]}


def metrics(source2d, camset="all", config=CONFIG):
    return {s.name: p for s in STAGES if (p := s.metrics_path("b1", camset, source2d, config))}


def benchmarks(source2d, camset="all", config=CONFIG):
    return {s.name: p for s in STAGES if (p := s.benchmark_paths("b1", camset, CAMERAS, source2d, config))}


def test_a_video_bout_has_every_stage_s_metrics_in_data_flow_order():
    assert list(metrics("video")) == ["track", "pose2d", "triangulate", "fit", "physics"]
    assert metrics("video")["fit"] == "results/fit/b1/all.metrics.json"


def test_a_bout_with_keypoints_has_no_video_stage_metrics_but_its_source_rule_s_benchmarks():
    assert list(metrics("keypoints")) == ["triangulate", "fit", "physics"]
    found = benchmarks("keypoints")
    assert list(found) == ["ingest", "pose2d", "triangulate", "fit", "physics"]
    assert found["pose2d"] == ["benchmarks/import_keypoints/b1/cam01.tsv", "benchmarks/import_keypoints/b1/cam02.tsv"]
    assert found["ingest"] == ["benchmarks/ingest/b1.tsv"] and found["fit"] == ["benchmarks/fit/b1/all.tsv"]
    assert benchmarks("video")["track"] == ["benchmarks/track/b1/cam01.tsv", "benchmarks/track/b1/cam02.tsv"]


def test_a_bout_without_a_2d_source_rule_is_only_ingested():
    assert "none" not in SOURCE_RULES
    assert metrics("none") == {} and benchmarks("none") == {"ingest": ["benchmarks/ingest/b1.tsv"]}


def test_physics_runs_on_the_configured_camera_sets_only():
    assert "physics" not in metrics("ground_truth", "pair") and "physics" not in benchmarks("ground_truth", "pair")
    on_pair = {"physics_camsets": ["pair"]}
    assert "physics" in metrics("ground_truth", "pair", on_pair) and "physics" not in metrics("ground_truth",
                                                                                              config=on_pair)
    assert STAGE_BY_NAME["physics"].camsets({}) == ("all",)  # the default
    assert STAGE_BY_NAME["fit"].camsets(on_pair) is None  # the other stages run on every camera set


def test_every_rule_with_a_script_passes_the_code_version_of_that_script():
    import re

    checked = 0
    for smk in sorted((REPO / "workflow" / "rules").glob("*.smk")):
        for name, body in re.findall(r"^rule (\w+):\n((?:(?:[ \t]+.*)?\n)*)", smk.read_text(), re.M):
            script = re.search(r'^\s+script:\n\s+"([^"]+)"', body, re.M)
            if script:
                assert f'code=script_code("{script.group(1)}")' in body, f"rule {name} in {smk.name}"
                checked += 1
    assert checked >= 12
