"""Metrics of the physics stage for qa/metrics.json: tracking error, interpenetration, floor, feet, falls, residuals.

Both the simulated motion and the kinematic input are measured on the same capsule bodies (the humanoids' geoms,
foot boxes as capsules) with :mod:`ringcap.eval`, so their plausibility figures compare like with like.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ringcap.eval import (accel_error_mm_s2, floor_penetration_mm, foot_skating_mm, interpenetration_depth_mm, mpjpe_mm,
                          person_mapping)
from ringcap.io.ground_truth import ROLE_BOXER
from ringcap.physics.feasibility import cop_overhang_mm
from ringcap.physics.frame import result_in_frame, sequence_in_frame
from ringcap.physics.humanoid import HumanoidModel
from ringcap.physics.kinematics import forward_bodies
from ringcap.physics.mpc import PhysicsResult
from ringcap.physics.reference import SmplSequence, person_qpos

FOOT_JOINTS_SMPL = (7, 8, 10, 11)  # ankles and feet (toes)
CONTACT_HEIGHT_M = 0.05  # a foot joint this close to the floor is in contact (ringcap.eval.foot_skating_mm's default)


def kinematic_bodies(model: HumanoidModel, fit: SmplSequence) -> tuple[np.ndarray, np.ndarray]:
    """The kinematic fit posed on the humanoids -> joints (K, T, 24, 3) m and capsules (K, T, 24, 2, 3) m."""
    qpos = np.stack([person_qpos(fit, k, body) for k, body in enumerate(model.persons)])
    return forward_bodies(model, qpos)


def _pair_penetration_mm(capsules: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """(K, T, G, 2, 3), (K, G) -> (T,) mm deepest overlap over all person pairs."""
    K, T = capsules.shape[:2]
    depth = np.zeros(T)
    for a in range(K):
        for b in range(a + 1, K):
            depth = np.maximum(depth, interpenetration_depth_mm(capsules[a], radii[a], capsules[b], radii[b]))
    return depth


def _lowest_z(capsules: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """(K, T, G, 2, 3), (K, G) -> (T, K) m lowest capsule point per person."""
    low = capsules[..., 2].min(axis=-1) - radii[:, None, :]
    return low.min(axis=-1).T


def _feet(joints: np.ndarray) -> np.ndarray:
    """(K, T, 24, 3) -> (T, 4K, 3) foot joints of everyone."""
    feet = joints[:, :, FOOT_JOINTS_SMPL]
    return feet.transpose(1, 0, 2, 3).reshape(joints.shape[1], -1, 3)


def _per_person_penetration_mm(capsules: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """(K, T, G, 2, 3), (K, G) -> (K, T) mm deepest overlap of each person with anyone else."""
    K, T = capsules.shape[:2]
    depth = np.zeros((K, T))
    for a in range(K):
        for b in range(a + 1, K):
            d = np.nan_to_num(interpenetration_depth_mm(capsules[a], radii[a], capsules[b], radii[b]))
            depth[a], depth[b] = np.maximum(depth[a], d), np.maximum(depth[b], d)
    return depth


def per_frame_plausibility(result: PhysicsResult, model: HumanoidModel, fit: SmplSequence, floor_z_m: float = 0.0
                           ) -> dict[str, np.ndarray]:
    """Before (the kinematic fit posed on the humanoids) and after (the simulation), per person and frame, all
    (K, T): ``penetration_mm`` / ``kinematic_penetration_mm`` (capsule overlap with another person),
    ``floor_penetration_mm`` / ``kinematic_floor_penetration_mm`` and ``feet_in_contact`` /
    ``kinematic_feet_in_contact`` (foot joints -- ankles, toes -- within ``CONTACT_HEIGHT_M`` of the floor, the
    test of the foot-skate measure)."""
    kin_joints, kin_caps = kinematic_bodies(model, fit)
    out = {}
    for prefix, joints, caps in (("", result.joints, result.capsules), ("kinematic_", kin_joints, kin_caps)):
        out[prefix + "penetration_mm"] = _per_person_penetration_mm(caps, result.radii)
        out[prefix + "floor_penetration_mm"] = np.maximum(0.0, floor_z_m - _lowest_z(caps, result.radii).T) * 1000.0
        out[prefix + "feet_in_contact"] = np.sum(joints[:, :, FOOT_JOINTS_SMPL, 2] - floor_z_m < CONTACT_HEIGHT_M,
                                                 axis=-1)
    return out


def jitter_mm_s3(joints: np.ndarray, fps: float) -> float:
    """Jitter: mean norm of the joints' jerk (the third difference times fps^3), (K, T, J, 3) m, NaN where absent
    -> mm/s^3, over the samples finite in all four frames of the difference (NaN when there are none)."""
    x = np.asarray(joints, dtype=np.float64)
    if x.shape[1] < 4:
        return float("nan")
    jerk = (x[:, 3:] - 3.0 * x[:, 2:-1] + 3.0 * x[:, 1:-2] - x[:, :-3]) * fps ** 3
    norm = np.linalg.norm(jerk, axis=-1) * 1000.0
    finite = norm[np.isfinite(norm)]
    return float(finite.mean()) if finite.size else float("nan")


def _accel_error(joints: np.ndarray, truth: np.ndarray, fps: float) -> float:
    """(K, T, J, 3) m estimate and truth, NaN where absent -> mean acceleration error mm/s^2 (ringcap.eval)."""
    return float(accel_error_mm_s2(joints.transpose(1, 0, 2, 3), truth.transpose(1, 0, 2, 3), fps,
                                   np.isfinite(joints).all(axis=-1).transpose(1, 0, 2)))


def _masked(values: np.ndarray, present: np.ndarray) -> np.ndarray:
    """(K, T, ...) float -> a copy with NaN where the person is absent ((K, T) bool ``present`` False)."""
    out = np.array(values, dtype=np.float64, copy=True)
    out[~present] = np.nan
    return out


def _nanmax(values: np.ndarray) -> float:
    finite = np.asarray(values)[np.isfinite(values)]
    return float(finite.max()) if finite.size else 0.0


def _median_of(values: np.ndarray) -> float | None:
    finite = np.asarray(values, np.float64)
    finite = finite[np.isfinite(finite)]
    return float(np.median(finite)) if finite.size else None


def _figures(result: PhysicsResult, kin_joints: np.ndarray, kin_caps: np.ndarray, present: np.ndarray,
             persons: list[int], overhang: dict[str, np.ndarray]) -> dict[str, Any]:
    """Tracking and plausibility figures of the persons ``persons`` over their present frames (floor frame);
    ``overhang``: (K, T) mm of :func:`ringcap.physics.feasibility.cop_overhang_mm` for the simulation ("") and the fit
    ("kinematic_")."""
    sel = lambda a: _masked(a[persons], present[persons])  # noqa: E731
    joints, caps, kin_j, kin_c = sel(result.joints), sel(result.capsules), sel(kin_joints), sel(kin_caps)
    radii = result.radii[persons]
    ref = sel(result.reference_joints) if result.reference_joints is not None else None
    weight_pct = (result.residual_force_n / result.body_weight_n[:, None] * 100.0)[persons][present[persons]]
    lost = result.lost[persons] & present[persons]
    starts = np.diff(lost.astype(np.int8), axis=1, prepend=0) > 0
    many = len(persons) > 1
    return {
        "present_frames": int(present[persons].sum()),
        "mpjpe_ref_mm": float(mpjpe_mm(joints, kin_j)),
        # against the floor-consistent reference actually tracked, and how far that is from the fit
        "mpjpe_tracked_reference_mm": float(mpjpe_mm(joints, ref)) if ref is not None else None,
        "reference_correction_mm": float(mpjpe_mm(ref, kin_j)) if ref is not None else None,
        "penetration_max_mm": _nanmax(_pair_penetration_mm(caps, radii)) if many else 0.0,
        "floor_penetration_max_mm": _nanmax(floor_penetration_mm(_lowest_z(caps, radii))),
        "foot_skate_mm": foot_skating_mm(_feet(joints)),
        "falls": int(starts.sum()),
        "lost_frames": int(lost.sum()),
        "residual_force_pct_median": float(np.median(weight_pct)) if weight_pct.size else None,
        "residual_force_pct_max": float(np.max(weight_pct)) if weight_pct.size else None,
        "residual_torque_nm_median": _median_of(result.residual_torque_nm[persons][present[persons]]),
        # the least residual any tracker needs to follow the motion exactly, as the centre of pressure's overhang
        # beyond the feet (the fit's: how physical the input is; the simulation's: what its residual bought)
        "cop_overhang_mm_median": _median_of(overhang[""][persons][present[persons]]),
        "kinematic_cop_overhang_mm_median": _median_of(overhang["kinematic_"][persons][present[persons]]),
        "kinematic_penetration_max_mm": _nanmax(_pair_penetration_mm(kin_c, radii)) if many else 0.0,
        "kinematic_floor_penetration_max_mm": _nanmax(floor_penetration_mm(_lowest_z(kin_c, radii))),
        "kinematic_foot_skate_mm": foot_skating_mm(_feet(kin_j)),
        "jitter_mm_s3": jitter_mm_s3(joints, result.fps),
        "kinematic_jitter_mm_s3": jitter_mm_s3(kin_j, result.fps),
    }


def physics_metrics(result: PhysicsResult, model: HumanoidModel, fit: SmplSequence,
                    gt_joints: np.ndarray | None = None, seconds: float | None = None,
                    gt_roles: Sequence[str] | None = None) -> dict[str, Any]:
    """Metrics of the simulated motion against the kinematic fit (and ground-truth joints (G, T, 24, 3) m on the
    same frames when given, any person order: persons are matched on the kinematic fit), over the frames where
    each person is present (``fit.present``), overall and per person (``per_person``, keyed by person id);
    ``seconds`` is the stage's run time when known. Smoothness: ``jitter_mm_s3`` / ``kinematic_jitter_mm_s3``
    (mean joint jerk, :func:`jitter_mm_s3`); with the truth also ``accel_error_mm_s2`` /
    ``kinematic_accel_error_mm_s2`` (mean joint acceleration error, ``ringcap.eval.accel_error_mm_s2``) and the
    truth's own ``truth_jitter_mm_s3``. ``gt_roles`` (G,): each true person's role (None: all boxers); the
    overall figures against the truth are the boxers', every matched person (the referee too) has his own in
    ``per_person``, and where the truth has more than boxers ``per_role`` holds each role's. Floor, skate and
    contact figures are measured in the floor frame of the simulation (``result.world_to_floor``; floor z = 0),
    distances between joints are frame-free. Dynamic feasibility: ``kinematic_cop_overhang_mm_median`` (the fit)
    and ``cop_overhang_mm_median`` (the simulation), ``feasibility.cop_overhang_mm`` at the median frame."""
    w2f = result.world_to_floor if result.world_to_floor is not None else np.eye(4)
    pelvis = np.stack([p.rest_joints[0] for p in model.persons])
    floor_result = result_in_frame(result, w2f)
    floor_fit = sequence_in_frame(fit, w2f, pelvis)
    kin_joints, kin_caps = kinematic_bodies(model, floor_fit)
    kin_qpos = np.stack([person_qpos(floor_fit, k, body) for k, body in enumerate(model.persons)])
    overhang = {"": cop_overhang_mm(model, floor_result.qpos, result.fps),
                "kinematic_": cop_overhang_mm(model, kin_qpos, result.fps)}
    present = fit.present
    K = result.lost.shape[0]
    out: dict[str, Any] = {"frames": int(result.lost.shape[1]), "persons": int(K),
                           **_figures(floor_result, kin_joints, kin_caps, present, list(range(K)), overhang),
                           "timings_s": {k: round(v, 3) for k, v in result.timings_s.items()},
                           "world_to_floor": [[float(v) for v in row] for row in w2f]}
    per_person = {str(int(pid)): _figures(floor_result, kin_joints, kin_caps, present, [k], overhang)
                  for k, pid in enumerate(result.person_ids)}
    if gt_joints is not None:
        roles = np.asarray(gt_roles if gt_roles is not None else [ROLE_BOXER] * len(gt_joints), dtype=object)
        if len(roles) != len(gt_joints):
            raise ValueError(f"{len(roles)} roles for {len(gt_joints)} true persons")
        kin_world = _masked(kinematic_bodies(model, fit)[0], present)
        sim_world = _masked(result.joints, present)
        ref_world = _masked(result.reference_joints, present) if result.reference_joints is not None else None
        mapping = person_mapping(kin_world.transpose(1, 0, 2, 3), gt_joints.transpose(1, 0, 2, 3))

        def against_truth(mine: list[int]) -> dict[str, float]:
            truth = gt_joints[[mapping[k] for k in mine]]
            return {"mpjpe_mm": float(mpjpe_mm(sim_world[mine], truth)),
                    "kinematic_mpjpe_mm": float(mpjpe_mm(kin_world[mine], truth)),
                    # the floor-consistent reference the tracker followed: how much of the physics' departure
                    # from the truth its corrections of the fit make, and how much the tracking
                    **({"reference_mpjpe_mm": float(mpjpe_mm(ref_world[mine], truth))} if ref_world is not None
                       else {}),
                    "accel_error_mm_s2": _accel_error(sim_world[mine], truth, result.fps),
                    "kinematic_accel_error_mm_s2": _accel_error(kin_world[mine], truth, result.fps),
                    "truth_jitter_mm_s3": jitter_mm_s3(_masked(truth, present[mine]), result.fps)}

        boxers = sorted(k for k, g in mapping.items() if roles[g] == ROLE_BOXER)
        if boxers:
            out.update(against_truth(boxers))
        for k in sorted(mapping):
            per_person[str(int(result.person_ids[k]))].update(against_truth([k]))
        if (roles != ROLE_BOXER).any():
            out["per_role"] = {role: {**against_truth(mine), "persons": len(mine)} for role in dict.fromkeys(roles)
                               if (mine := sorted(k for k, g in mapping.items() if roles[g] == role))}
    out["per_person"] = per_person
    if seconds is not None:
        out["seconds"] = float(seconds)
    return out
