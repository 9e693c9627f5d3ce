"""Physics over a bout's segments: each segment tracks the joined fit over its context from the fit at its first
frame (segments run in parallel, not from the previous one's state); :func:`join_results` cross-fades consecutive
segments over all the frames they share (:func:`ringcap.segments.crossfade_weights`) into the bout's motion.

Blend: root position, hinge angles, velocities, controls, the tracked reference and the residual magnitudes
linearly, the root quaternion along the great circle (slerp, sign-aligned, unit length). The joints and capsules
are *recomputed* by MuJoCo's forward kinematics of the blended qpos (a blend of joints would not be a pose of the
body), the before/after columns on them. Per-frame events of one simulation (contact depths and counts, lost
tracking) are taken from the segment that weighs more at the frame.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from ringcap.errors import StageError
from ringcap.physics.frame import result_in_frame, sequence_in_frame
from ringcap.physics.humanoid import HumanoidModel
from ringcap.physics.kinematics import forward_bodies
from ringcap.physics.metrics import per_frame_plausibility
from ringcap.physics.mpc import PhysicsResult
from ringcap.physics.reference import SmplSequence
from ringcap.segments import Segment, SegmentPlan, crossfade_weights, shared_frames

_LINEAR = ("qvel", "ctrl", "residual_force_n", "residual_torque_nm", "reference_joints")
_TAKEN = ("penetration_mm", "floor_penetration_mm", "n_contacts", "lost")


def slice_sequence(seq: SmplSequence, segment: Segment, bout: str = "") -> SmplSequence:
    """The fit over the segment's context frames (``seq`` on consecutive bout frames covering them)."""
    a = int(segment.context_start - seq.frames[0])
    b = a + segment.n_context
    if a < 0 or b > seq.n_frames:
        raise StageError(f"segment {segment.index} (frames {segment.context_start}..{segment.context_stop - 1}) "
                         f"lies outside the fit's frames {seq.frames[0]}..{seq.frames[-1]}", bout=bout)
    return replace(seq, frames=seq.frames[a:b], global_orient=seq.global_orient[:, a:b],
                   body_pose=seq.body_pose[:, a:b], transl=seq.transl[:, a:b],
                   present_mask=None if seq.present_mask is None else seq.present_mask[:, a:b])


def slerp_quaternions(a: np.ndarray, b: np.ndarray, w: np.ndarray) -> np.ndarray:
    """(..., 4) unit quaternions (w, x, y, z) a, b and weights (...,) of b -> the great-circle blend, unit length
    (b's sign is flipped onto a's hemisphere first: q and -q are one rotation)."""
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    dot = (a * b).sum(-1)
    b = np.where(dot[..., None] < 0, -b, b)
    dot = np.clip(np.abs(dot), -1.0, 1.0)
    theta = np.arccos(dot)
    sin = np.sin(theta)
    small = sin < 1e-9
    with np.errstate(invalid="ignore", divide="ignore"):
        wa = np.where(small, 1.0 - w, np.sin((1.0 - w) * theta) / sin)
        wb = np.where(small, w, np.sin(w * theta) / sin)
    out = wa[..., None] * a + wb[..., None] * b
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


def blend_qpos(old: np.ndarray, new: np.ndarray, w: np.ndarray) -> np.ndarray:
    """(..., 70) qpos, weights (...,) of ``new`` -> root position and hinges linearly, root quaternion slerped."""
    out = (1.0 - w[..., None]) * old + w[..., None] * new
    out[..., 3:7] = slerp_quaternions(old[..., 3:7], new[..., 3:7], w)
    return out


def join_results(pieces: Sequence[PhysicsResult], plan: SegmentPlan, model: HumanoidModel, fit: SmplSequence,
                 world_to_floor: np.ndarray, bout: str = "") -> PhysicsResult:
    """Segment results (world frame, one per segment of ``plan`` in order, each over its context) -> the bout's
    motion over the fit's frames (module docstring), with the before/after columns of :func:`track_bout`."""
    if len(pieces) != len(plan):
        raise StageError(f"{len(pieces)} physics segments for a plan of {len(plan)} segments", bout=bout)
    frames = fit.frames
    if frames[0] != plan.first_frame or len(frames) != plan.n_frames:
        raise StageError(f"the fit covers frames {frames[0]}..{frames[-1]}, the segment plan "
                         f"{plan.first_frame}..{plan.first_frame + plan.n_frames - 1}", bout=bout)
    first = pieces[0]
    K, T = len(first.person_ids), len(frames)
    joined = {name: np.zeros((K, T) + getattr(first, name).shape[2:], dtype=getattr(first, name).dtype)
              for name in ("qpos", *_LINEAR, *_TAKEN) if getattr(first, name) is not None}
    timings: dict[str, float] = {}
    previous = None
    for seg, piece in zip(plan.segments, pieces):
        if not np.array_equal(piece.frames, np.arange(seg.context_start, seg.context_stop)):
            raise StageError(f"physics segment {seg.index} covers frames {piece.frames[0]}..{piece.frames[-1]}, "
                             f"its plan {seg.context_start}..{seg.context_stop - 1}", bout=bout)
        if not np.array_equal(piece.person_ids, first.person_ids):
            raise StageError(f"physics segment {seg.index} has persons {piece.person_ids.tolist()}, segment 0 "
                             f"{first.person_ids.tolist()}", bout=bout)
        at = slice(seg.context_start - plan.first_frame, seg.context_stop - plan.first_frame)
        n_shared = shared_frames(previous, seg)  # only those hold an older piece to blend with
        # over all of them: two simulations of the same frames differ by their tracking errors, and the longer the
        # ramp the smaller the acceleration it adds (a lead-in where the newer one is not used doubled it on a test)
        w = crossfade_weights(seg.n_context, n_shared)
        wk = np.broadcast_to(w, (K, len(w)))
        qpos = piece.qpos.copy()
        qpos[:, :n_shared] = blend_qpos(joined["qpos"][:, at][:, :n_shared], piece.qpos[:, :n_shared],
                                        wk[:, :n_shared])
        joined["qpos"][:, at] = qpos
        for name in _LINEAR:
            if name in joined:
                shape = (1, len(w)) + (1,) * (joined[name].ndim - 2)
                joined[name][:, at] = (1.0 - w.reshape(shape)) * joined[name][:, at] + w.reshape(shape) * getattr(
                    piece, name)
        wins = w >= 0.5  # the newer piece weighs at least as much as the older (their weights add to 1)
        for name in _TAKEN:
            joined[name][:, at] = np.where(wins.reshape((1, -1) + (1,) * (joined[name].ndim - 2)),
                                           getattr(piece, name), joined[name][:, at])
        for key, value in piece.timings_s.items():
            timings[key] = timings.get(key, 0.0) + value
        previous = seg
    joints, capsules = forward_bodies(model, joined["qpos"])
    result = PhysicsResult(frames.copy(), first.person_ids.copy(), first.fps, joined["qpos"], joined["qvel"],
                           joined["ctrl"], joints, capsules, first.radii, joined["residual_force_n"],
                           joined["residual_torque_nm"], first.body_weight_n, joined["penetration_mm"],
                           joined["floor_penetration_mm"], joined["n_contacts"], joined["lost"], timings,
                           joined.get("reference_joints"), present=fit.present.copy())
    pelvis = np.stack([p.rest_joints[0] for p in model.persons])
    result.plausibility = per_frame_plausibility(result_in_frame(result, world_to_floor), model,
                                                 sequence_in_frame(fit, world_to_floor, pelvis))
    result.world_to_floor = np.asarray(world_to_floor, dtype=np.float64)
    return result
