"""The referee: circles the boxers at a distance, walks in when they clinch, steps between them as they break and
walks away again; and the walking body he shares with the people outside the ropes (:mod:`ringcap.synth.crowd`).

A walker moves on the boxers' machinery: a path of the stance centre and a facing, feet that step onto it one at a
time and stay planted between steps (:func:`ringcap.synth.footwork.step_feet`), pelvis, spine and legs (two-bone
IK onto the ankles) from :func:`ringcap.synth.motion._body_and_legs` with the boxers' blade angles and forward
pitch taken out, and arms by two-bone IK, hanging with a small swing against the opposite foot.

The referee's path lives in the pair's frame (midpoint and axis of the two boxers' pelvises). Wherever his body
would overlap a boxer's (:func:`body_overlap_m`, spheres along every bone), his distance from the pair's midpoint
grows and the path is solved again; the boxers' motion is never changed. Lengths m, angles rad, times s.
"""

from __future__ import annotations

import logging
from dataclasses import replace

import numpy as np

from ringcap.synth import kinematics as kin
from ringcap.synth import motion as mo
from ringcap.synth.footwork import FeetTrack, step_feet
from ringcap.synth.repertoire import min_jerk

LOG = logging.getLogger(__name__)
DEG = np.pi / 180.0
CIRCLE_RADIUS_M = 2.0  # referee's distance from the pair's midpoint while they box ...
CIRCLE_SWING_M = 0.4  # ... give or take this (slow sinusoid): 1.6-2.4 m
CIRCLE_WANDER_RAD = 0.45  # his angle around the pair wanders this much about the side of their axis
BESIDE_CLINCH_M = 0.6  # distance from the midpoint (across the axis) while the boxers are clinched
APPROACH_S = 1.2  # walk in from the circle over this long once a clinch starts
# The clinch flag ends as the boxers are back at about 1 m (pelvis to pelvis): only then is there room between them.
STEP_IN_BEFORE_END_S = 0.35  # step in toward the midpoint this long before the clinch ends ...
STEP_IN_S = 0.45  # ... taking this long (how close he gets is set by the boxers' bodies: CLEARANCE_M)
HOLD_BETWEEN_S = 0.35  # stay between them this long after the clinch ends, then
LEAVE_S = 1.3  # walk back out to the circle over this long
PUSH_AHEAD_S = 0.25  # an overlap at t pushes the path from t - this on (the body lags the stepping feet)
CLEARANCE_M = 0.02  # the referee's body spheres stay this far from a boxer's
RING_MARGIN_M = 0.45  # the referee's stance centre stays this far inside the ropes' square (ring_half_m)
FEET_HALF_WIDTH_M = 0.11
TOE_OUT_RAD = 8 * DEG
UPRIGHT_LEAN_RAD = -16 * DEG  # cancels the boxers' forward chest pitch (motion.BASE_CHEST_PITCH): upright walker
BONE_SAMPLES = 3  # spheres along each bone between its two joints' spheres


def body_spheres(joints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joints (T, 24, 3) m -> sphere centres (T, S, 3) m and radii (S,) m covering the body like capsules: every
    joint's sphere (:data:`ringcap.synth.motion.JOINT_RADIUS_M`) and BONE_SAMPLES along each bone, radii
    interpolated between its two joints'."""
    parent, child = kin.PARENTS[1:], np.arange(1, 24)
    f = np.arange(1, BONE_SAMPLES + 1) / (BONE_SAMPLES + 1)
    a, b = joints[:, parent], joints[:, child]
    along = a[:, :, None] + f[None, None, :, None] * (b - a)[:, :, None]  # (T, 23, k, 3)
    radii = mo.JOINT_RADIUS_M[parent][:, None] * (1 - f) + mo.JOINT_RADIUS_M[child][:, None] * f
    centres = np.concatenate([joints, along.reshape(joints.shape[0], -1, 3)], axis=1)
    return centres, np.concatenate([mo.JOINT_RADIUS_M, radii.reshape(-1)])


def body_overlap_m(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Joints of two people (T, 24, 3) m -> (T,) deepest overlap of their body spheres, m (positive = overlap)."""
    ca, ra = body_spheres(a)
    cb, rb = body_spheres(b)
    sq = (np.einsum("tsk,tsk->ts", ca, ca)[:, :, None] + np.einsum("tsk,tsk->ts", cb, cb)[:, None]
          - 2 * np.einsum("tsk,tuk->tsu", ca, cb))
    dist = np.sqrt(np.maximum(sq, 0.0))
    return (ra[:, None] + rb[None] - dist).max(axis=(1, 2))


def neutral_feet(centre: np.ndarray, facing: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(T, 2) m stance centre and (T,) rad facing -> feet side by side, toes slightly out: (T, 2, 2) xy [left,
    right] m and (T, 2) yaw rad."""
    left = np.stack([-np.sin(facing), np.cos(facing)], axis=-1)
    xy = np.stack([centre + FEET_HALF_WIDTH_M * left, centre - FEET_HALF_WIDTH_M * left], axis=1)
    return xy, np.stack([facing + TOE_OUT_RAD, facing - TOE_OUT_RAD], axis=1)


def _hanging_arms(me: mo._Solve, joints: np.ndarray, feet: FeetTrack, forward_m: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Hand targets and elbow poles (T, 2, 3) [left, right]: arms hanging, elbows soft and behind, each hand
    swinging with the opposite foot; ``forward_m`` (T,) brings both hands forward."""
    fwd, left, up = mo._chest_frame(me.glob)
    centre = feet.ankle_m.mean(axis=1)
    targets, poles = np.zeros((len(joints), 2, 3)), np.zeros((len(joints), 2, 3))
    for hand in (0, 1):
        lateral = 1.0 if hand == 0 else -1.0
        shoulder = joints[:, mo.J["left_shoulder"] + hand]
        swing = 0.4 * np.sum((feet.ankle_m[:, 1 - hand] - centre) * fwd, axis=-1)
        reach = 0.9 * me.arm_length_m[hand]
        targets[:, hand] = (shoulder - reach * up + (0.05 + swing + forward_m)[:, None] * fwd
                            + 0.06 * lateral * left)
        poles[:, hand] = -fwd + 0.3 * lateral * left
    return targets, poles


def walking_body(shape: mo.BoxerShape, centre: np.ndarray, facing: np.ndarray, fps: float, floor_z_m: float = 0.0,
                 sway_rad: np.ndarray | None = None, hands_forward_m: np.ndarray | None = None) -> mo._Solve:
    """Solve a walker following ``centre`` (T, 2) m facing ``facing`` (T,) rad, feet on the floor at
    ``floor_z_m``; ``sway_rad`` (T,) bends the upper body sideways, ``hands_forward_m`` (T,) lifts the hands."""
    T = len(facing)
    xy, yaw = neutral_feet(centre, facing)
    feet = step_feet(xy, yaw, fps, shape.ankle_height_m)
    if floor_z_m:
        feet = FeetTrack(feet.ankle_m + np.array([0.0, 0.0, floor_z_m]), feet.yaw, feet.planted)
    z = np.zeros(T)
    # clinch = 1 switches off the boxers' blade (pelvis and chest turned from the facing): a walker stands square
    ch = mo._Channels(twist=z.copy(), lean=np.full(T, UPRIGHT_LEAN_RAD),
                      side=z.copy() if sway_rad is None else sway_rad, crouch=z.copy(), shift=z.copy(),
                      block=z.copy(), clinch=np.ones(T))
    solve = mo._body_and_legs(shape, facing, feet, ch, fps, 1.0)
    joints, _ = solve.fk()
    targets, poles = _hanging_arms(solve, joints, feet, np.zeros(T) if hands_forward_m is None else hands_forward_m)
    mo._solve_arms(solve, targets, poles)
    return solve


def finish_walker(solve: mo._Solve, t: np.ndarray, label: np.ndarray | None = None) -> mo.BoxerMotion:
    """A solved walker -> its motion; ``action`` is 'walk' while a foot steps, else 'stand', unless ``label``
    (T,) object gives a frame its own ('' = none)."""
    out = mo._finish(solve, [], t)
    action = np.where(solve.feet.planted.all(axis=1), "stand", "walk").astype(object)
    if label is not None:
        action = np.where(label != "", label, action)
    return replace(out, action=action)


def pair_frame(boxers: tuple[mo.BoxerMotion, ...]) -> tuple[np.ndarray, np.ndarray]:
    """The boxers' midpoint (T, 2) m (their pelvises') and axis angle (T,) rad (boxer 0 -> 1, unwrapped; a lone
    boxer's facing)."""
    pelvis = [b.joints[:, 0, :2] for b in boxers]
    if len(boxers) == 1:
        hips = boxers[0].joints[:, mo.J["left_hip"], :2] - boxers[0].joints[:, mo.J["right_hip"], :2]
        return pelvis[0], np.unwrap(np.arctan2(hips[:, 1], hips[:, 0]) - np.pi / 2)
    d = pelvis[1] - pelvis[0]
    return 0.5 * (pelvis[0] + pelvis[1]), np.unwrap(np.arctan2(d[:, 1], d[:, 0]))


def clinch_windows(clinch: np.ndarray, fps: float) -> list[tuple[float, float]]:
    """(T,) bool -> (start, end) s of each run of clinch frames."""
    edges = np.diff(np.concatenate([[0], clinch.astype(np.int8), [0]]))
    starts, ends = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0] - 1
    return [(s / fps, e / fps) for s, e in zip(starts, ends)]


def referee_plan(rng: np.random.Generator, t: np.ndarray, clinch: np.ndarray, fps: float
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The referee's wish in the pair's frame: distance from the midpoint (T,) m, angle from the pair's axis (T,)
    rad (about +-90 deg: he keeps to one side of it) and step-in weight (T,) in [0, 1] (1 = heading for the
    midpoint, between the boxers)."""
    side = float(rng.choice([-1.0, 1.0]))
    f_wander, f_radius = rng.uniform(0.04, 0.1), rng.uniform(0.05, 0.12)
    wander = CIRCLE_WANDER_RAD * np.sin(2 * np.pi * f_wander * t + rng.uniform(0, 2 * np.pi))
    radius = CIRCLE_RADIUS_M + CIRCLE_SWING_M * np.sin(2 * np.pi * f_radius * t + rng.uniform(0, 2 * np.pi))
    near, between = np.zeros_like(t), np.zeros_like(t)
    for start, end in clinch_windows(clinch, fps):
        leave = end + HOLD_BETWEEN_S
        near = np.maximum(near, min_jerk((t - start) / APPROACH_S) * (1 - min_jerk((t - leave) / LEAVE_S)))
        step_in = end - STEP_IN_BEFORE_END_S
        between = np.maximum(between, min_jerk((t - step_in) / STEP_IN_S)
                             * (1 - min_jerk((t - leave) / (0.5 * LEAVE_S))))
    distance = (1 - near) * radius + near * BESIDE_CLINCH_M * (1 - between)
    angle = side * np.pi / 2 + (1 - near) * wander
    return distance, angle, between


def _window_max(x: np.ndarray, before: int, after: int) -> np.ndarray:
    """(T,) -> (T,) max of x over frames [t - before, t + after] (clipped to the bout)."""
    padded = np.pad(x, (before, after))
    return np.max([padded[k:k + len(x)] for k in range(before + after + 1)], axis=0)


def referee_motion(shape: mo.BoxerShape, boxers: tuple[mo.BoxerMotion, ...], clinch: np.ndarray, fps: float,
                   rng: np.random.Generator, ring_half_m: float, iterations: int = 20) -> mo.BoxerMotion:
    """The referee's motion around ``boxers`` (their clinch flag ``clinch`` (T,)), inside the ropes' square of
    half-size ``ring_half_m``; action labels 'walk', 'stand', 'break' (stepping in between the boxers). Logs a
    warning if ``iterations`` pushes leave him overlapping a boxer (not seen on the seeds tested)."""
    T = len(clinch)
    t = np.arange(T) / fps
    mid, theta = pair_frame(boxers)
    distance, angle, between = referee_plan(rng, t, clinch, fps)
    push = np.zeros(T)
    half = ring_half_m - RING_MARGIN_M
    ahead = max(1, int(round(PUSH_AHEAD_S * fps)))
    for _ in range(iterations):
        r = distance + push
        direction = theta + angle
        centre = np.clip(mid + r[:, None] * np.stack([np.cos(direction), np.sin(direction)], axis=-1), -half, half)
        centre = mo._smooth(centre, fps, 0.3)
        facing = direction + np.pi  # toward the pair, across its axis
        solve = walking_body(shape, centre, facing, fps, hands_forward_m=0.1 * between)
        joints = solve.fk()[0]
        overlap = np.max([body_overlap_m(joints, b.joints) for b in boxers], axis=0) + CLEARANCE_M
        if overlap.max() <= 0:
            break
        grown = _window_max(np.maximum(overlap, 0.0), ahead // 4, ahead)
        push = push + 1.5 * mo._smooth(grown, fps, 0.3) + 0.01 * (grown > 0)
    else:
        if overlap.max() > CLEARANCE_M:  # within the clearance but not touching is fine
            LOG.warning("synth referee: %d pushes left him %.0f mm into a boxer (%d frames)", iterations,
                        1000 * (overlap.max() - CLEARANCE_M), int((overlap > CLEARANCE_M).sum()))
    label = np.where(between > 0.5, "break", "").astype(object)
    return finish_walker(solve, t, label)
