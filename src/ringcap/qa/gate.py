"""The 2D checks of a bout x camera set from its keypoint tables alone (rule ``checks_2d``, beside association):
detections that do not look like people (low keypoint confidence) get a ``fail`` naming the cameras even when the
association then finds nobody and the bout's QA page is never built."""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np

from ringcap.io.keypoints2d import Keypoints2D
from ringcap.qa.camera_evidence import camera_evidence_of
from ringcap.qa.checks import run_checks, verdict
from ringcap.qa.check_settings import CheckSettings
from ringcap.qa.evidence_types import BoutEvidence

# (Only the 2D tables are read here, so that a change to a later stage's code does not re-run these checks.)


def check_2d(bout: str, camset: str, manifest: Mapping[str, Any], keypoints: Keypoints2D, cameras: Sequence[str],
             settings: CheckSettings = CheckSettings()) -> dict[str, Any]:
    """``{"bout", "camset", "verdict": {"status", "reasons"}, "checks": [...]}`` of one camera set's 2D keypoints
    (``cameras``: the set's cameras; ``manifest``: the ingest manifest, for fps and the 2D source)."""
    fps = float(manifest.get("fps") or 0.0)
    frames = (np.arange(int(keypoints.frame.min()), int(keypoints.frame.max()) + 1) if len(keypoints)
              else np.zeros(0, np.int64))
    evidence = BoutEvidence(frames, fps, None, camera_evidence_of(keypoints, cameras, frames, fps))
    stages: dict[str, dict] = {"track": {}, "pose2d": {}} if manifest.get("source2d") == "video" else {}
    findings = run_checks(evidence, stages, settings)
    return {"bout": bout, "camset": camset, "verdict": verdict(findings), "checks": [f.as_json() for f in findings]}


def failure_message(result: dict[str, Any]) -> str | None:
    """One line listing every failed 2D check of a :func:`check_2d` result (None unless its verdict is ``fail``)."""
    if result["verdict"]["status"] != "fail":
        return None
    failed = [c["message"] for c in result["checks"] if c["severity"] == "fail"]
    return (f"bout {result['bout']!r}, camera set {result['camset']!r}: 2D checks failed: " + "; ".join(failed)
            + " (levels: qa.checks)")
