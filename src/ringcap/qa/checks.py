"""Named QA checks per stage and the verdict of a bout x camera set (ok / warn / fail, with reasons).

Each check reads the evidence of :mod:`ringcap.qa.evidence` (measured from the bout's own tables: no ground truth)
or a stage's metrics, compares it with its levels in ``qa.checks`` (:class:`CheckSettings`) and, when a level is
crossed, says what it means in words a user acts on. Evidence per person is judged per person (a boxer seen by two
cameras only is named, not averaged away with the other); evidence per camera per camera.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, Callable, Iterable, Mapping

import numpy as np

from ringcap.qa.check_settings import CheckSettings, Levels
from ringcap.qa.evidence_types import BoutEvidence

SEVERITY_ORDER = {"ok": 0, "warn": 1, "fail": 2}


@dataclass(frozen=True)
class Finding:
    """One check that fired: ``subject`` is a camera, ``person #k`` or ``bout``; ``value`` in the check's unit."""

    check: str
    stage: str
    severity: str  # "warn" | "fail"
    subject: str
    value: float
    level: float
    message: str
    first_frame: int | None = None  # a frame range to look at, where the check can tell one
    last_frame: int | None = None

    def as_json(self) -> dict[str, Any]:
        return {k: v for k, v in asdict(self).items() if v is not None}


def grade(value: float | None, levels: Levels, low_is_bad: bool) -> tuple[str, float] | None:
    """(severity, level crossed) or None when ``value`` passes (or is unknown)."""
    if value is None or not np.isfinite(value):
        return None
    for severity in ("fail", "warn"):
        level = getattr(levels, severity)
        if level is not None and (value < level if low_is_bad else value > level):
            return severity, float(level)
    return None


def _median(values: np.ndarray | None) -> float | None:
    if values is None:
        return None
    finite = np.asarray(values, np.float64)
    finite = finite[np.isfinite(finite)]
    return float(np.median(finite)) if finite.size else None


def _worst_range(evidence: BoutEvidence, values: np.ndarray | None, bad: Callable[[np.ndarray], np.ndarray]
                 ) -> tuple[int | None, int | None]:
    """First and last bout frame of the longest run where ``bad(values)`` holds (None, None when none)."""
    if values is None or len(evidence.frames) == 0:
        return None, None
    with np.errstate(invalid="ignore"):
        mask = bad(np.asarray(values, np.float64)) & np.isfinite(values)
    if not mask.any():
        return None, None
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    starts, stops = edges[::2], edges[1::2]
    k = int(np.argmax(stops - starts))
    return int(evidence.frames[starts[k]]), int(evidence.frames[stops[k] - 1])


class _Collector:
    def __init__(self, settings: CheckSettings) -> None:
        self.settings = settings
        self.findings: list[Finding] = []

    def above_warn(self, check: str) -> Callable[[np.ndarray], np.ndarray]:
        """Frames whose value is above ``check``'s warn level (none when it has no warn level)."""
        level = self.settings.levels(check).warn
        return lambda a: a > (np.inf if level is None else level)

    def judge(self, check: str, stage: str, subject: str, value: float | None, low_is_bad: bool,
              message: Callable[[float, float], str], frames: tuple[int | None, int | None] = (None, None)) -> None:
        graded = grade(value, self.settings.levels(check), low_is_bad)
        if graded is not None and value is not None:  # (grade gives None for a missing value)
            severity, level = graded
            self.findings.append(Finding(check, stage, severity, subject, float(value), level,
                                         f"{subject}: {message(float(value), level)}", *frames))


def _camera_checks(c: _Collector, evidence: BoutEvidence, stages: Mapping[str, Any]) -> None:
    stage2d = "pose2d" if "pose2d" in stages else "keypoints2d"
    for cam, e in evidence.cameras.items():
        if e.n_detections == 0:
            c.findings.append(Finding("keypoint_confidence", stage2d, "warn", cam, 0.0, 0.0,
                                      f"{cam}: no detection with a confident keypoint in this camera"))
            continue
        c.judge("keypoint_confidence", stage2d, cam, e.mean_confidence, True,
                lambda v, lv: f"mean keypoint confidence {v:.2f} (< {lv:g}) over {e.n_detections} detections: "
                              f"the 2D model does not see people in this camera")
        reference = stages.get("pose2d", {}).get("per_camera", {}).get(cam, {})
        if reference.get("reference_persons"):  # the bout brings imported keypoints beside the video
            n_ref = reference["reference_persons"]
            c.judge("reference_recall", "pose2d", cam, reference.get("reference_recall50"), True,
                    lambda v, lv: f"the tracked boxes meet {v:.0%} of the {n_ref} persons of the imported keypoints "
                                  f"(IoU >= 0.5; < {lv:.0%}): the detector misses people the reference holds (or "
                                  f"the reference holds people this video does not show)")
        c.judge("associated_share", "associate", cam, e.associated_share, True,
                lambda v, lv: f"{v:.0%} of its {e.n_detections} detections associated with a person seen by "
                              f"another camera (< {lv:.0%}): the rest agree with no other view (not people, or a "
                              f"wrong calibration)")
        bout_s = len(evidence.frames) / evidence.fps if evidence.fps > 0 else 0.0
        # A track cannot outlast the bout: pieces spanning (nearly) all of a short bout are not fragments.
        whole_bout = e.track_segment_s is not None and bout_s > 0 and e.track_segment_s >= 0.9 * bout_s
        if "track" in stages and not whole_bout:
            c.judge("track_segment_s", "track", cam, e.track_segment_s, True,
                    lambda v, lv: f"tracks break into short pieces ({e.n_track_segments} segments, median "
                                  f"{v:.2f} s < {lv:g} s): boxes flicker or identities fragment")


def _person_checks(c: _Collector, evidence: BoutEvidence, stages: Mapping[str, Any]) -> None:
    n_cams_set = len(evidence.cameras)
    for pid, s in evidence.persons.items():
        who = f"person #{pid}"
        if s.reprojection_px is not None:
            value = _median(s.reprojection_px)
            c.judge("reprojection_error_px", "triangulate", who, value, False,
                    lambda v, lv: f"median reprojection error {v:.1f} px (> {lv:g} px): the views disagree on "
                                  f"this boxer's joints (wrong matches across cameras or calibration)",
                    _worst_range(evidence, s.reprojection_px, c.above_warn("reprojection_error_px")))
        if s.views is not None:
            value = _median(s.views)
            if value is None and s.present is not None and s.present.any():
                c.findings.append(Finding("views_per_joint", "triangulate", "fail", who, 0.0, 2.0,
                                          f"{who}: never triangulated (no joint seen by two views): all of this "
                                          f"boxer's 3D is filled in"))
            else:
                seen = ", ".join(s.cameras_seen) or "none"
                c.judge("views_per_joint", "triangulate", who, value, True,
                        lambda v, lv: f"median {v:.1f} views per triangulated joint (< {lv:g}; cameras used: "
                                      f"{seen}): weak 3D evidence for this boxer"
                                      + (" (the camera set has only these cameras)"
                                         if len(s.cameras_seen) == n_cams_set else ""))
        if s.filled is not None:
            value = _median_share(s.filled)
            c.judge("filled_share", "triangulate", who, value, False,
                    lambda v, lv: f"{v:.0%} of present joints are spline- or EKF-filled, not triangulated "
                                  f"(> {lv:.0%}): much of this boxer's 3D motion is interpolated",
                    _worst_range(evidence, s.filled, lambda a: a > 0.5))
        c.judge("bone_length_cv", "triangulate", who, s.bone_length_cv, False,
                lambda v, lv: f"limb lengths vary by {v:.0%} over the bout (> {lv:.0%}): joints jump between "
                              f"people or body parts")
        if s.fit_residual_mm is not None:
            c.judge("fit_residual_mm", "fit", who, _median(s.fit_residual_mm), False,
                    lambda v, lv: f"fitted body {v:.0f} mm from the triangulated joints (> {lv:g} mm): the "
                                  f"body model cannot take this pose, or the triangulation is not a body",
                    _worst_range(evidence, s.fit_residual_mm, c.above_warn("fit_residual_mm")))
        if s.fit_reprojection_px is not None:
            c.judge("fit_reprojection_px", "fit", who, _median(s.fit_reprojection_px), False,
                    lambda v, lv: f"fitted body lands {v:.1f} px from the 2D detections (> {lv:g} px)")
        feet = s.physics_feet_height_m if s.physics_feet_height_m is not None else s.fit_feet_height_m
        if feet is not None:
            stage = "physics" if s.physics_feet_height_m is not None else "fit"
            height = _median(feet)
            below = height is not None and height < 0
            c.judge("feet_height_m", stage, who, None if height is None else abs(height), False,
                    lambda v, lv: (f"the lower foot is {v * 100:.0f} cm {'below' if below else 'above'} the floor "
                                   f"at the median frame (more than {lv * 100:g} cm): the body "
                                   f"{'sinks into the floor' if below else 'floats'} (scale, floor or calibration)"),
                    _worst_range(evidence, feet, lambda a: np.abs(a) > (c.settings.feet_height_m_warn or np.inf)))
        if s.lost is not None:
            lost = np.nan_to_num(np.asarray(s.lost, np.float64)) > 0.5
            known = np.isfinite(np.asarray(s.lost, np.float64))
            if known.any():
                share = float(lost[known].mean())
                c.judge("lost_share", "physics", who, share, False,
                        lambda v, lv: f"physics lost tracking in {int(lost.sum())} of {int(known.sum())} frames "
                                      f"({v:.0%} > {lv:.0%}): the simulated motion is not this boxer's",
                        _worst_range(evidence, np.asarray(s.lost, np.float64), lambda a: a > 0.5))
                falls = int((np.diff(lost.astype(np.int8), prepend=0) > 0).sum())
                c.judge("falls", "physics", who, float(falls), False,
                        lambda v, lv: f"the humanoid fell (lost tracking) {int(v)} time(s) (> {lv:g}): check "
                                      f"the frames where it did")
    if evidence.n_boxers and evidence.persons:
        n, expected = len(evidence.persons), evidence.n_boxers + evidence.n_referees
        who = f"{evidence.n_boxers} boxers" + (f" and {evidence.n_referees} referee(s)" if evidence.n_referees else "")
        c.judge("extra_persons", "associate", "bout", float(n - expected) if n > expected
                else None, False, lambda v, lv: f"{n} persons triangulated for {who}: "
                                                f"identities fragment or people outside the ring are reconstructed")
        c.judge("missing_persons", "associate", "bout", float(expected - n) if n < expected
                else None, False, lambda v, lv: f"only {n} of {who} triangulated")


def _median_share(values: np.ndarray) -> float | None:
    finite = np.asarray(values, np.float64)
    finite = finite[np.isfinite(finite)]
    return float(finite.mean()) if finite.size else None


def _stage_metric_checks(c: _Collector, stages: Mapping[str, Any]) -> None:
    """The fit's residual against the triangulation's noise, per person; physics' floor correction, its departure
    from what it tracked and its residual force, judged per person where the stage reports persons (the bout's
    figure would hide which boxer is off the floor), else on the bout's figure."""
    fit_persons = stages.get("fit", {}).get("per_person") or {}
    for pid, figures in sorted(fit_persons.items(), key=lambda kv: int(kv[0])):
        noise = figures.get("triangulation_noise_mm")
        c.judge("fit_residual_over_noise", "fit", f"person #{pid}", figures.get("residual_over_noise"), False,
                lambda v, lv: f"fitted body {figures.get('residual_to_triangulated_mm', float('nan')):.0f} mm from "
                              f"the triangulated joints, {v:.1f}x the {noise:.0f} mm the triangulation's own noise "
                              f"explains (> {lv:g}x): priors, smoothing or the body model decide this fit, not "
                              f"the evidence")
    physics = stages.get("physics", {})
    per_person = physics.get("per_person") or {}
    subjects = ([(f"person #{pid}", figures) for pid, figures in sorted(per_person.items(), key=lambda kv: int(kv[0]))]
                if per_person else [("bout", physics)])
    for who, figures in subjects:
        c.judge("reference_correction_mm", "physics", who, figures.get("reference_correction_mm"), False,
                lambda v, lv: f"physics had to move the fit's joints by {v:.0f} mm on average to make it "
                              f"floor-consistent (> {lv:g} mm): the fit is off the floor or through it")
        c.judge("physics_departure_mm", "physics", who, figures.get("mpjpe_tracked_reference_mm"), False,
                lambda v, lv: f"the simulated body ends {v:.0f} mm on average from the floor-consistent fit it "
                              f"tracked (> {lv:g} mm): the physics motion is not this fit's")
        c.judge("residual_force_pct", "physics", who, figures.get("residual_force_pct_median"), False,
                lambda v, lv: f"median root residual force {v:.0f} % of body weight (> {lv:g} %): the motion is "
                              f"held up by a force no boxer has")


def _role_checks(c: _Collector, stages: Mapping[str, Any]) -> None:
    """The roles (``stages.triangulate.roles``, :mod:`ringcap.triangulate.roles`) are told apart by how close the
    boxers stay to each other: where another person stays nearly as close to a boxer, they are ambiguous."""
    roles = stages.get("triangulate", {}).get("roles") or {}
    boxers = [pid for pid, r in roles.items() if r.get("role") == "boxer"]
    others = [pid for pid, r in roles.items() if r.get("role") != "boxer"]
    if len(boxers) < 2 or not others:
        return
    def distance(a: str, b: str) -> float | None:
        return roles[a]["others"].get(b, {}).get("distance_m")

    pair = [d for a in boxers for b in boxers if a < b and (d := distance(a, b)) is not None]
    near = [(d, a, b) for a in boxers for b in others if (d := distance(a, b)) is not None]
    if not pair or not near:
        return
    gap, boxer, other = min(near)
    c.judge("role_margin_m", "triangulate", f"person #{other}", gap - max(pair), True,
            lambda v, lv: f"stays {gap:.2f} m from boxer #{boxer}, the boxers {max(pair):.2f} m from each other "
                          f"(margin {v:.2f} < {lv:g} m): which persons are the boxers is ambiguous")


def run_checks(evidence: BoutEvidence, stages: Mapping[str, Any], settings: CheckSettings = CheckSettings()
               ) -> list[Finding]:
    """Every finding of one bout x camera set, fails first, then by stage order and subject."""
    c = _Collector(settings)
    _camera_checks(c, evidence, stages)
    _person_checks(c, evidence, stages)
    _stage_metric_checks(c, stages)
    _role_checks(c, stages)
    order = {s: i for i, s in enumerate(("ingest", "track", "pose2d", "keypoints2d", "associate", "triangulate",
                                         "fit", "physics"))}
    return sorted(c.findings, key=lambda f: (-SEVERITY_ORDER[f.severity], order.get(f.stage, 99), f.subject))


def verdict(findings: Iterable[Finding]) -> dict[str, Any]:
    """``{"status": "ok" | "warn" | "fail", "reasons": [message, ...]}`` (fails first)."""
    findings = list(findings)
    status = max((f.severity for f in findings), key=SEVERITY_ORDER.__getitem__, default="ok")
    return {"status": status, "reasons": [f"{f.stage}: {f.message}" for f in findings]}
