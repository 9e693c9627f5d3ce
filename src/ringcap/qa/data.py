"""What a bout's QA page is built from: the paths a rule hands over, and the tables read from them.

Every input but the manifest is optional; a page section whose input is absent is skipped (later stages add their
tables here as they land).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np
import pyarrow as pa

from ringcap.associate import Association, read_association
from ringcap.body import BodyModelData, load_body_model
from ringcap.cameras import Rig
from ringcap.fit.result import SMPLFit, read_smpl_fit
from ringcap.errors import StageError
from ringcap.io import tables
from ringcap.io.calibration import read_calibration
from ringcap.io.keypoints2d import Keypoints2D, read_camera_set
from ringcap.joints import COCO17
from ringcap.triangulate.stage import Joints3D, Source
from ringcap.triangulate.table import read_joints3d

PathLike = str | os.PathLike[str]
N_JOINTS = len(COCO17)


@dataclass(frozen=True)
class QAInputs:
    """Paths of one bout x camera set's stage outputs; ``None`` / empty where the stage did not run."""

    manifest: PathLike
    calibration: PathLike | None = None
    keypoints: Sequence[PathLike] = ()
    association: PathLike | None = None
    joints3d: PathLike | None = None
    cameras: Sequence[str] = ()  # the camera set (all calibrated cameras when empty)
    physics: PathLike | None = None  # the physics stage's per-frame table (ringcap.physics.stage)
    fit: PathLike | None = None  # the fit stage's SMPL table (ringcap.fit.result)
    ground_truth_2d: PathLike | None = None  # a synthetic bout's true 2D keypoints (ground_truth/keypoints2d.parquet)
    body_model: PathLike | None = None  # the body model the fit used (None: the shipped one)


@dataclass(frozen=True, eq=False)
class BoutData:
    """The tables of one bout x camera set, as read for the QA page."""

    bout: str
    camset: str
    manifest: Mapping[str, Any]
    rig: Rig | None = None
    keypoints: Keypoints2D | None = None
    association: Association | None = None
    joints: Joints3D | None = None
    metrics: Mapping[str, Any] = field(default_factory=dict)
    physics: pa.Table | None = None  # the physics stage's table: frame, person_id, before / after columns
    fit: SMPLFit | None = None
    ground_truth_2d: pa.Table | None = None  # columns bout_frame, camera, person, x_px, y_px (17 each), ...
    body: BodyModelData | None = None  # the body model of ``fit``

    @property
    def fps(self) -> float:
        return float(self.manifest.get("fps") or 0.0)

    def video(self, camera: str) -> tuple[str | None, int]:
        """(video path or None, frame offset: video frame i shows bout frame i + offset) of ``camera``."""
        entry = self.manifest.get("cameras", {}).get(camera, {})
        return entry.get("video"), int(entry.get("offset_frames") or 0)


def load_bout_data(bout: str, camset: str, inputs: QAInputs, metrics: Mapping[str, Any]) -> BoutData:
    """Read every input that is given; raises :class:`StageError` naming the bout and file when one is unreadable."""
    with open(inputs.manifest, encoding="utf-8") as fh:
        manifest = json.load(fh)
    rig = None
    if inputs.calibration:
        rig = read_calibration(inputs.calibration, "opencv_json")
        if inputs.cameras:
            rig = rig.subset(inputs.cameras)
    try:
        keypoints = read_camera_set(inputs.keypoints) if inputs.keypoints else None
        association = read_association(inputs.association) if inputs.association else None
    except StageError as exc:
        raise StageError(str(exc), bout=bout) from exc
    joints = read_joints3d(inputs.joints3d, bout) if inputs.joints3d else None
    physics = tables.read(inputs.physics, "physics", bout=bout)[0] if inputs.physics else None
    try:
        fit = read_smpl_fit(inputs.fit) if inputs.fit else None
    except StageError as exc:
        raise StageError(str(exc), bout=bout) from exc
    body = load_body_model(inputs.body_model) if inputs.fit else None
    gt2d = (tables.read(inputs.ground_truth_2d, "gt_keypoints2d", bout=bout,
                        columns=["bout_frame", "camera", "person", "x_px", "y_px"])[0]
            if inputs.ground_truth_2d else None)
    return BoutData(bout, camset, manifest, rig, keypoints, association, joints, metrics, physics=physics, fit=fit,
                    body=body, ground_truth_2d=gt2d)


def person_confidence(data: BoutData) -> np.ndarray | None:
    """(T, P, 17) mean 2D detector confidence over the views associated with each person (NaN: no view), on the
    frame grid of ``data.joints``; None without keypoints, association or joints."""
    if data.keypoints is None or data.association is None or data.joints is None:
        return None
    joints, assoc = data.joints, data.association
    shape = (len(joints.frame), len(joints.person_id), N_JOINTS)
    total, count = np.zeros(shape), np.zeros(shape)
    ti = assoc.frame - (joints.frame[0] if len(joints.frame) else 0)
    pi = np.searchsorted(joints.person_id, assoc.person_id)
    ok = (ti >= 0) & (ti < shape[0]) & (pi < shape[1])
    ok[ok] &= joints.person_id[pi[ok]] == assoc.person_id[ok]
    conf = np.nan_to_num(data.keypoints.confidence[assoc.row[ok]])
    np.add.at(total, (ti[ok], pi[ok]), conf)
    np.add.at(count, (ti[ok], pi[ok]), 1.0)
    with np.errstate(invalid="ignore"):
        return np.where(count > 0, total / np.maximum(count, 1), np.nan)


SOURCE_NAMES: dict[int, str] = {int(s): s.name.lower() for s in Source}
