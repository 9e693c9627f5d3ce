"""The physics stage's door: ``track_bout`` (kinematic fit -> simulated multi-person motion) and its Arrow table.

``kind = "physics"`` -- one row per bout frame and person:

=====================  ==============================  ==========================================================
frame                  int32                           bout frame
person_id              int8                            person
qpos                   fixed_size_list<float64>[70]    root position m, root quaternion (w, x, y, z), 63 hinge
                                                       angles rad (SMPL joints 1..21, Euler order per
                                                       ``humanoid.EULER_ORDER``)
qvel                   fixed_size_list<float64>[69]    root linear m/s (world), angular rad/s (root frame), hinges
ctrl                   fixed_size_list<float32>[69]    63 servo targets rad, 6 root residuals in [-1, 1] of bound
smpl24_m               fixed_size_list<float64>[72]    SMPL-24 joints x (x, y, z), m, world
residual_force_n       float32                         magnitude of the root residual force, N
residual_torque_nm     float32                         magnitude of the root residual torque, N m
penetration_mm         float32                         deepest overlap with another person's geoms, mm
floor_penetration_mm   float32                         deepest geom point below the floor, mm
n_contacts             int16                           touching geom pairs with other persons
lost                   bool                            tracking lost here (person reset to the reference)
=====================  ==============================  ==========================================================

Before / after, per frame (:func:`ringcap.physics.metrics.per_frame_plausibility`, on the capsule bodies; the
columns above come from MuJoCo's contacts): ``kinematic_penetration_mm`` (float32, the kinematic fit's overlap with
another person, mm), ``kinematic_floor_penetration_mm`` (float32, mm), ``feet_in_contact`` and
``kinematic_feet_in_contact`` (int8: foot joints -- ankles, toes -- within 5 cm of the floor, simulated / fit).
"""

from __future__ import annotations

import numpy as np
import pyarrow as pa

from ringcap.body import BodyModelData
from ringcap.errors import StageError
from ringcap.io.tables import PHYSICS_SCHEMA  # the table contract (ringcap.io.tables)
from ringcap.physics.frame import invert, result_in_frame, sequence_in_frame
from ringcap.physics.humanoid import HumanoidModel, build_humanoids, person_body
from ringcap.physics.metrics import per_frame_plausibility
from ringcap.physics.mpc import PhysicsResult, Tracker
from ringcap.physics.reference import SmplSequence
from ringcap.physics.settings import PhysicsSettings

KIND = "physics"

BEFORE_AFTER = ("kinematic_penetration_mm", "kinematic_floor_penetration_mm", "feet_in_contact",
                "kinematic_feet_in_contact")


def build_bout_model(body: BodyModelData, fit: SmplSequence, settings: PhysicsSettings) -> HumanoidModel:
    """The joint model of a bout's persons from their betas (K, S)."""
    persons = [person_body(body, b, settings.humanoid) for b in fit.betas]
    return build_humanoids(persons, settings.humanoid, collision_margin_m=settings.tracking.collision_margin_m)


def track_bout(model: HumanoidModel, fit: SmplSequence, fps: float, settings: PhysicsSettings,
               bout: str = "", world_to_floor: np.ndarray | None = None, *, segment: bool = False
               ) -> PhysicsResult:
    """Track the kinematic fit (K persons x T frames at ``fps`` Hz, the bout's world) with the physics humanoids
    -> PhysicsResult in the bout's world. The simulation runs in the floor frame ``world_to_floor`` (4, 4) (the
    ground stage's; identity: the world's z = 0 is the floor), where the MuJoCo floor is the plane z = 0.
    ``segment``: ``fit`` is one time segment of the bout (:mod:`ringcap.physics.join`), where a person of the bout
    may be absent throughout."""
    if fit.n_frames < 2:
        raise StageError(f"physics needs at least 2 frames, the fit has {fit.n_frames}", bout=bout)
    if fit.n_persons != len(model.persons):
        raise StageError(f"the fit has {fit.n_persons} persons, the model {len(model.persons)}", bout=bout)
    if not np.all(np.diff(fit.frames) == 1):
        raise StageError("the fit's frames are not consecutive; the physics stage needs a gap-free fit", bout=bout)
    if not (fit.present.any() if segment else fit.present.any(axis=1).all()):
        # a segment (``segment``) of a bout may miss a person throughout: he waits parked, as where he is absent
        raise StageError("nobody is present in these frames" if segment else "a person of the fit is present in no "
                         "frame", bout=bout)
    if fps <= 0:
        raise StageError(f"fps must be positive, got {fps}", bout=bout)
    w2f = np.eye(4) if world_to_floor is None else np.asarray(world_to_floor, dtype=np.float64)
    pelvis = np.stack([p.rest_joints[0] for p in model.persons])
    floor_fit = sequence_in_frame(fit, w2f, pelvis)
    result = Tracker(model, floor_fit, fps, settings).run()
    result.plausibility = per_frame_plausibility(result, model, floor_fit)
    out = result_in_frame(result, invert(w2f))
    out.world_to_floor = w2f
    return out


def _fixed(values: np.ndarray, width: int, dtype: pa.DataType) -> pa.FixedSizeListArray:
    return pa.FixedSizeListArray.from_arrays(pa.array(np.ascontiguousarray(values).reshape(-1), type=dtype), width)


def to_table(result: PhysicsResult) -> pa.Table:
    """PhysicsResult -> the ``physics`` table (rows ordered by person, then frame; only the frames where a person is
    present, ``result.present``); the before/after columns are null when ``result.plausibility`` was not
    computed."""
    K, T = result.lost.shape
    keep = (result.present if result.present is not None else np.ones((K, T), dtype=bool)).reshape(-1)
    n = int(keep.sum())
    flat = lambda a: a.reshape(K * T, *a.shape[2:])[keep]  # noqa: E731
    extra = result.plausibility or {}
    before_after = [pa.array(flat(extra[name]), PHYSICS_SCHEMA.field(name).type) if name in extra
                    else pa.nulls(n, PHYSICS_SCHEMA.field(name).type) for name in BEFORE_AFTER]
    return pa.Table.from_arrays([
        pa.array(np.tile(result.frames, K)[keep], pa.int32()),
        pa.array(np.repeat(result.person_ids, T)[keep], pa.int8()),
        _fixed(flat(result.qpos), 70, pa.float64()), _fixed(flat(result.qvel), 69, pa.float64()),
        _fixed(flat(result.ctrl).astype(np.float32), 69, pa.float32()),
        _fixed(flat(result.joints), 72, pa.float64()),
        pa.array(flat(result.residual_force_n), pa.float32()), pa.array(flat(result.residual_torque_nm), pa.float32()),
        pa.array(flat(result.penetration_mm), pa.float32()), pa.array(flat(result.floor_penetration_mm), pa.float32()),
        pa.array(flat(result.n_contacts), pa.int16()), pa.array(flat(result.lost)), *before_after,
    ], schema=PHYSICS_SCHEMA)
