"""QA checks and verdicts: every check fires on crafted evidence and stays silent on demo-like evidence; the
evidence itself is measured from the tables; the verdict lands in metrics.json and on top of the page."""

from __future__ import annotations

import json
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from ringcap.errors import ConfigError
from ringcap.qa.check_settings import CHECKS, CheckSettings, Levels
from ringcap.qa.checks import grade, run_checks, verdict
from ringcap.qa.data import BoutData, load_bout_data
from ringcap.qa.evidence import (BoutEvidence, CameraEvidence, PersonSeries, bone_length_cv, camera_evidence,
                                 gather_evidence, track_segments)
from ringcap.qa.settings import QASettings
from ringcap.settings import parse_settings
from support import tiny_rig
from test_qa_pages import SKELETON_M, association_of, build_page, scene_keypoints, write_qa_bout

T = 90  # frames of the crafted bout (3 s at 30 fps)
CAMERAS = ("cam01", "cam02", "cam03", "cam04")


def demo_camera(name: str, **changes) -> CameraEvidence:
    """A camera as the demo's look: confident detections, nearly all associated, long track segments."""
    base = CameraEvidence(name, n_detections=2 * T, mean_confidence=0.78, associated_share=0.97,
                          track_segment_s=3.0, n_track_segments=2, confidence_per_frame=np.full(T, 0.78))
    return replace(base, **changes)


def demo_person(**changes) -> PersonSeries:
    """A boxer as the demo's look: 3 px reprojection, 3-4 views, little filling, a standing fit on the floor."""
    base = PersonSeries(
        reprojection_px=np.full(T, 3.0), views=np.full(T, 4.0), filled=np.full(T, 0.05), present=np.ones(T, bool),
        cameras_seen=CAMERAS, bone_length_cv=0.05, fit_residual_mm=np.full(T, 25.0),
        fit_reprojection_px=np.full(T, 5.0), fit_feet_height_m=np.full(T, 0.03), physics_to_fit_mm=np.full(T, 17.0),
        penetration_mm=np.zeros(T), floor_penetration_mm=np.zeros(T), residual_force_n=np.full(T, 80.0),
        physics_feet_height_m=np.full(T, 0.02), lost=np.zeros(T))
    return replace(base, **changes)


DEMO_STAGES = {"track": {"idf1": 0.98}, "pose2d": {}, "physics": {"reference_correction_mm": 9.0,
                                                                  "residual_force_pct_median": 10.0}}


def demo_evidence(cameras=None, persons=None, n_boxers: int = 2) -> BoutEvidence:
    return BoutEvidence(np.arange(T), 30.0, n_boxers,
                        cameras if cameras is not None else {c: demo_camera(c) for c in CAMERAS},
                        persons if persons is not None else {0: demo_person(), 1: demo_person()})


def with_camera(name: str, **changes) -> BoutEvidence:
    cams = {c: demo_camera(c) for c in CAMERAS}
    cams[name] = demo_camera(name, **changes)
    return demo_evidence(cameras=cams)


def with_person(pid: int, **changes) -> BoutEvidence:
    persons = {0: demo_person(), 1: demo_person()}
    persons[pid] = demo_person(**changes)
    return demo_evidence(persons=persons)


lost_run = np.zeros(T)
lost_run[30:60] = 1.0
off_floor = np.full(T, 0.45)

# check -> (crafted evidence, stage metrics, severity, words the message must hold)
CRAFTED = {
    "keypoint_confidence": (with_camera("cam03", mean_confidence=0.16), DEMO_STAGES, "fail",
                            ["cam03", "0.16", "does not see people"]),
    "reference_recall": (demo_evidence(), {**DEMO_STAGES, "pose2d": {"per_camera": {
        "cam01": {"reference_persons": 200, "reference_recall50": 0.9},
        "cam02": {"reference_persons": 299, "reference_recall50": 0.04}, "cam03": {"reference_persons": 0}}}},
        "fail", ["cam02", "4% of the 299 persons", "misses people"]),
    "associated_share": (with_camera("cam02", associated_share=0.1), DEMO_STAGES, "fail", ["cam02", "10%"]),
    "track_segment_s": (with_camera("cam04", track_segment_s=0.2, n_track_segments=40), DEMO_STAGES, "warn",
                        ["cam04", "40 segments"]),
    "extra_persons": (demo_evidence(persons={0: demo_person(), 1: demo_person(), 2: demo_person()}), DEMO_STAGES,
                      "warn", ["3 persons", "2 boxers"]),
    "missing_persons": (demo_evidence(persons={0: demo_person()}), DEMO_STAGES, "warn", ["only 1 of 2"]),
    "role_margin_m": (demo_evidence(), {**DEMO_STAGES, "triangulate": {"roles": {
        "0": {"role": "boxer", "others": {"1": {"distance_m": 1.2}, "2": {"distance_m": 1.3}}},
        "1": {"role": "boxer", "others": {"0": {"distance_m": 1.2}, "2": {"distance_m": 2.4}}},
        "2": {"role": "referee", "others": {"0": {"distance_m": 1.3}, "1": {"distance_m": 2.4}}}}}},
        "warn", ["person #2", "1.30 m from boxer #0", "ambiguous"]),
    "reprojection_error_px": (with_person(1, reprojection_px=np.full(T, 31.0)), DEMO_STAGES, "fail",
                              ["person #1", "31.0 px"]),
    "views_per_joint": (with_person(1, views=np.full(T, 2.0), cameras_seen=("cam01", "cam02")), DEMO_STAGES, "warn",
                        ["person #1", "cam01, cam02", "weak 3D evidence"]),
    "filled_share": (with_person(0, filled=np.full(T, 0.8)), DEMO_STAGES, "fail", ["person #0", "80%"]),
    "bone_length_cv": (with_person(0, bone_length_cv=0.4), DEMO_STAGES, "fail", ["person #0", "40%"]),
    "fit_residual_mm": (with_person(1, fit_residual_mm=np.full(T, 70.0)), DEMO_STAGES, "warn", ["person #1", "70 mm"]),
    "fit_residual_over_noise": (demo_evidence(), {**DEMO_STAGES, "fit": {"per_person": {
        "0": {"residual_to_triangulated_mm": 18.0, "triangulation_noise_mm": 25.0, "residual_over_noise": 0.72},
        "1": {"residual_to_triangulated_mm": 80.0, "triangulation_noise_mm": 20.0, "residual_over_noise": 4.0}}}},
        "fail", ["person #1", "80 mm", "4.0x the 20 mm", "not the evidence"]),
    "fit_reprojection_px": (with_person(0, fit_reprojection_px=np.full(T, 50.0)), DEMO_STAGES, "fail",
                            ["person #0", "50.0 px"]),
    "reference_correction_mm": (demo_evidence(), {**DEMO_STAGES, "physics": {"reference_correction_mm": 130.0}},
                                "fail", ["130 mm", "floor-consistent"]),
    "physics_departure_mm": (demo_evidence(), {**DEMO_STAGES, "physics": {"per_person": {
        "0": {"mpjpe_tracked_reference_mm": 14.0}, "1": {"mpjpe_tracked_reference_mm": 97.0}}}}, "warn",
        ["person #1", "97 mm", "not this fit's"]),
    "lost_share": (with_person(1, lost=np.r_[np.zeros(3), np.ones(T - 3)]), DEMO_STAGES, "fail",
                   ["person #1", "87 of 90 frames"]),
    "falls": (with_person(0, lost=lost_run), DEMO_STAGES, "warn", ["person #0", "1 time"]),
    "residual_force_pct": (demo_evidence(), {**DEMO_STAGES, "physics": {"residual_force_pct_median": 70.0}}, "fail",
                           ["70 %"]),
    "feet_height_m": (with_person(0, physics_feet_height_m=off_floor), DEMO_STAGES, "fail",
                      ["person #0", "45 cm above", "floats"]),
}


def test_every_configured_check_has_a_crafted_case() -> None:
    assert set(CRAFTED) == set(CHECKS)
    assert {f"{c}_{s}" for c in CHECKS for s in ("warn", "fail")} == set(CheckSettings.__dataclass_fields__)


def test_demo_like_evidence_passes_every_check() -> None:
    findings = run_checks(demo_evidence(), DEMO_STAGES)
    assert findings == []
    assert verdict(findings) == {"status": "ok", "reasons": []}


@pytest.mark.parametrize("check", sorted(CRAFTED))
def test_check_fires_on_crafted_input(check: str) -> None:
    evidence, stages, severity, words = CRAFTED[check]
    findings = run_checks(evidence, stages)
    mine = [f for f in findings if f.check == check]
    assert len(mine) == 1, findings
    assert mine[0].severity == severity
    for word in words:
        assert word in mine[0].message, (word, mine[0].message)
    # nothing else fires except what the crafted change implies (the lost run is also a fall)
    others = {f.check for f in findings} - {check}
    assert others <= {"lost_share", "falls"}, findings
    assert verdict(findings)["status"] == max((f.severity for f in findings), key=["warn", "fail"].index)


def test_disabled_levels_and_levels_from_the_config() -> None:
    evidence, stages, _, _ = CRAFTED["keypoint_confidence"]
    settings = parse_settings(QASettings, {"checks": {"keypoint_confidence_warn": 0.1,
                                                      "keypoint_confidence_fail": None}}, "qa")
    assert settings.checks.levels("keypoint_confidence") == Levels(warn=0.1, fail=None)
    assert run_checks(evidence, stages, settings.checks) == []  # 0.16 passes a warn level of 0.1
    strict = parse_settings(QASettings, {"checks": {"keypoint_confidence_warn": 0.9}}, "qa").checks
    assert {f.subject for f in run_checks(demo_evidence(), DEMO_STAGES, strict)} == set(CAMERAS)
    assert grade(None, Levels(1, 2), False) is None and grade(3.0, Levels(1, 2), False) == ("fail", 2.0)
    with pytest.raises(ConfigError, match="unknown key"):
        parse_settings(QASettings, {"checks": {"keypoint_conf_warn": 0.1}}, "qa")
    with pytest.raises(ConfigError, match="must be a number or null"):
        parse_settings(QASettings, {"checks": {"falls_warn": "often"}}, "qa")


def test_feet_below_the_floor_fire_too_and_the_fit_counts_without_physics() -> None:
    sunk = with_person(1, physics_feet_height_m=None, fit_feet_height_m=np.full(T, -0.22))
    (finding,) = run_checks(sunk, DEMO_STAGES)
    assert finding.stage == "fit" and finding.severity == "warn" and "22 cm below the floor" in finding.message


def test_a_boxer_seen_by_two_cameras_is_named_not_averaged_away() -> None:
    evidence, stages, _, _ = CRAFTED["views_per_joint"]
    findings = run_checks(evidence, stages)
    assert [f.subject for f in findings] == ["person #1"]
    assert "person #1" in verdict(findings)["reasons"][0]


def test_physics_figures_are_judged_per_person_when_the_stage_reports_persons() -> None:
    """The bystander's 320 mm floor correction must name him, not hide in the bout's mean (Pose2Sim, #15)."""
    physics = {"reference_correction_mm": 160.0, "residual_force_pct_median": 10.0,
               "per_person": {"0": {"reference_correction_mm": 8.0, "residual_force_pct_median": 9.0},
                              "1": {"reference_correction_mm": 320.0, "residual_force_pct_median": 71.0}}}
    findings = run_checks(demo_evidence(), {**DEMO_STAGES, "physics": physics})
    named = {(f.check, f.subject, f.severity) for f in findings}
    assert named == {("reference_correction_mm", "person #1", "fail"), ("residual_force_pct", "person #1", "fail")}
    assert any("320 mm" in f.message and f.message.startswith("person #1") for f in findings)


def test_verdict_lists_fails_before_warns() -> None:
    cams = {c: demo_camera(c) for c in CAMERAS}
    cams["cam01"] = demo_camera("cam01", track_segment_s=0.1)
    cams["cam02"] = demo_camera("cam02", mean_confidence=0.1)
    out = verdict(run_checks(demo_evidence(cameras=cams), DEMO_STAGES))
    assert out["status"] == "fail" and out["reasons"][0].startswith("pose2d: cam02:")
    assert out["reasons"][1].startswith("track: cam01:")



def test_tracks_spanning_a_short_bout_are_not_fragments() -> None:
    # A 20-frame bout (0.67 s): one 0.6 s track per boxer is the whole bout, not a track broken into pieces.
    cams = {c: demo_camera(c, track_segment_s=0.6, n_track_segments=2) for c in CAMERAS}
    short = replace(demo_evidence(cameras=cams), frames=np.arange(20))
    assert [f for f in run_checks(short, DEMO_STAGES) if f.check == "track_segment_s"] == []
    # The same pieces in the 3 s bout are fragments.
    assert {f.check for f in run_checks(demo_evidence(cameras=cams), DEMO_STAGES)} >= {"track_segment_s"}

# --- the evidence, measured from tables -----------------------------------------------------------------------

def test_track_segments_and_bone_length_cv() -> None:
    frames = np.array([0, 1, 2, 5, 6, 0, 1, 2, 3])
    ids = np.array([1, 1, 1, 1, 1, 2, 2, 2, 2])
    assert sorted(track_segments(frames, ids)) == [2, 3, 4]
    assert track_segments(frames, np.full(9, -1)) == []
    rng = np.random.default_rng(0)
    still = np.broadcast_to(SKELETON_M, (20, 17, 3)).copy()
    ok = np.ones((20, 17), bool)
    assert bone_length_cv(still, ok) < 1e-9
    jumpy = still + rng.normal(0, 0.15, still.shape)
    assert bone_length_cv(jumpy, ok) > 0.3
    assert bone_length_cv(still, np.zeros((20, 17), bool)) is None


def test_camera_evidence_from_the_tables() -> None:
    rig = tiny_rig(3)
    kp, who = scene_keypoints(rig, 20)
    data = BoutData("tiny", "all", {"fps": 30.0, "n_boxers": 2}, rig, kp, association_of(kp, who))
    cams = camera_evidence(data, np.arange(20))
    assert set(cams) == {"cam01", "cam02", "cam03"}
    assert cams["cam02"].mean_confidence == pytest.approx(0.9)
    assert cams["cam02"].associated_share == pytest.approx(1.0)
    assert cams["cam01"].associated_share == pytest.approx(2 / 3)  # one stray a frame in cam01
    assert cams["cam01"].track_segment_s is None  # imported keypoints: no per-view track ids
    low = replace(data, keypoints=replace_confidence(data.keypoints, "cam03", 0.1))
    assert camera_evidence(low, np.arange(20))["cam03"].mean_confidence == pytest.approx(0.1)
    findings = run_checks(gather_evidence(low), {})
    assert [f.subject for f in findings] == ["cam03"] and findings[0].check == "keypoint_confidence"
    assert findings[0].severity == "fail"


def replace_confidence(kp, camera: str, value: float):
    from ringcap.io.keypoints2d import Keypoints2D

    conf = np.array(kp.confidence)
    conf[kp.camera == camera] = value
    return Keypoints2D(kp.frame, kp.camera, kp.track_id, kp.xy, conf, kp.box)


def test_person_evidence_from_the_triangulation(tmp_path: Path) -> None:
    inputs = write_qa_bout(tmp_path, n_frames=30)
    evidence = gather_evidence(load_bout_data("tiny", "all", inputs, {}))
    assert set(evidence.persons) == {0, 1}
    p0, p1 = evidence.persons[0], evidence.persons[1]
    assert np.nanmedian(p0.reprojection_px) < 3.0 and np.nanmedian(p0.views) == 3
    assert p0.bone_length_cv < 0.05 and set(p0.cameras_seen) == {"cam01", "cam02", "cam03"}
    assert np.nanmax(p1.filled[12:16]) > 0.5 and np.nanmax(p0.filled) == 0.0  # GAP: one view, filled
    assert run_checks(evidence, {}) == []


# --- the verdict in metrics.json and on the page ---------------------------------------------------------------

def test_verdict_in_metrics_and_on_top_of_the_page(tmp_path: Path) -> None:
    inputs = write_qa_bout(tmp_path, n_frames=30)
    metrics, page = build_page(inputs, QASettings(overlay_frames=0, scrubber_max_frames=0))
    assert metrics["verdict"] == {"status": "ok", "reasons": []}
    json.dumps(metrics)  # serialisable
    assert page.index("id='verdict'") < page.index("<nav>")
    strict = QASettings(overlay_frames=0, scrubber_max_frames=0,
                        checks=CheckSettings(keypoint_confidence_warn=0.95, keypoint_confidence_fail=None))
    metrics, page = build_page(inputs, strict)
    assert metrics["verdict"]["status"] == "warn" and len(metrics["verdict"]["reasons"]) == 3
    assert all(r.startswith("keypoints2d: cam0") for r in metrics["verdict"]["reasons"])
    assert metrics["checks"][0]["check"] == "keypoint_confidence" and metrics["checks"][0]["level"] == 0.95
    assert "Verdict: <span class='badge'>warn</span>" in page and "does not see people" in page


# --- the 2D checks before association ---------------------------------------------------------------------------

def test_2d_checks_fail_naming_the_cameras_whose_detections_are_not_people() -> None:
    from ringcap.qa.gate import check_2d, failure_message

    rig = tiny_rig(3)
    kp, _ = scene_keypoints(rig, 20)
    manifest = {"fps": 30.0, "source2d": "keypoints"}
    good = check_2d("tiny", "all", manifest, kp, rig.names)
    assert good["verdict"] == {"status": "ok", "reasons": []} and failure_message(good) is None
    bad = check_2d("tiny", "all", manifest, replace_confidence(replace_confidence(kp, "cam01", 0.12), "cam03", 0.17),
                   rig.names)
    assert bad["verdict"]["status"] == "fail"
    assert [c["subject"] for c in bad["checks"]] == ["cam01", "cam03"]
    assert re.match(r"bout 'tiny', camera set 'all': 2D checks failed: cam01: mean keypoint confidence 0\.12.*; "
                    r"cam03: mean keypoint confidence 0\.17", failure_message(bad))
