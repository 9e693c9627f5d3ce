"""Footwork: where the two boxers stand and how their feet step, planted between steps.

The pair moves as a unit: a midpoint drifting inside the ring, an axis angle that changes while circling, and a
distance between the boxers (range, exchange, clinch). Each boxer's feet follow their stance positions by discrete
steps (one foot at a time, lifted, minimum-jerk), so a planted foot does not move at all.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ringcap.synth.repertoire import min_jerk

DEG = np.pi / 180.0
STANCE_HALF_LENGTH_M = 0.21  # lead/rear foot ahead/behind the stance centre
STANCE_HALF_WIDTH_M = 0.11
LEAD_FOOT_YAW = -20 * DEG  # toes turned toward the rear side (orthodox sign)
REAR_FOOT_YAW = -50 * DEG
STEP_DURATION_S = 0.26
STEP_LIFT_M = 0.05
STEP_TRIGGER_M = 0.09
STEP_TRIGGER_RAD = 14 * DEG
# In a clinch the feet stand square and wide under the hips: in the fighting stance the lead feet stood 8 cm apart
# along the pair axis at the clinch distance, so the two boxers' thighs and knees passed ~10 cm into each other.
CLINCH_HALF_LENGTH_M = 0.05
CLINCH_HALF_WIDTH_M = 0.16
# ... and both boxers' feet step to their own left: square to each other, their feet would meet toe to toe; so the
# left foot of one stands beside (not in front of) the other's right foot, 2x this apart across the pair axis
CLINCH_STAGGER_M = 0.06


@dataclass(frozen=True)
class FeetTrack:
    """Per-frame ankle targets of one boxer. ``ankle_m`` (T, 2, 3) [left, right] m, ``yaw`` (T, 2) rad,
    ``planted`` (T, 2) bool (a planted foot has the same position and yaw as in the previous frame)."""

    ankle_m: np.ndarray
    yaw: np.ndarray
    planted: np.ndarray


def stance_feet(center: np.ndarray, facing: np.ndarray, southpaw: bool, square: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray]:
    """(T, 2) m centre and (T,) rad facing -> desired feet: (T, 2, 2) xy [left, right] m and (T, 2) yaw rad.

    ``square`` (T,) in [0, 1] blends the fighting stance toward the clinch's square, wide one (None: fighting
    stance throughout, computed exactly as without it)."""
    fwd = np.stack([np.cos(facing), np.sin(facing)], axis=-1)
    left = np.stack([-np.sin(facing), np.cos(facing)], axis=-1)
    mirror = -1.0 if southpaw else 1.0  # orthodox: left foot leads
    half_length: float | np.ndarray = STANCE_HALF_LENGTH_M
    half_width: float | np.ndarray = STANCE_HALF_WIDTH_M
    if square is not None:
        w = np.asarray(square)[:, None]
        half_length = STANCE_HALF_LENGTH_M + w * (CLINCH_HALF_LENGTH_M - STANCE_HALF_LENGTH_M)
        half_width = STANCE_HALF_WIDTH_M + w * (CLINCH_HALF_WIDTH_M - STANCE_HALF_WIDTH_M)
        center = center + CLINCH_STAGGER_M * w * left
    lead = center + half_length * fwd + mirror * half_width * left
    rear = center - half_length * fwd - mirror * half_width * left
    lead_yaw = facing + mirror * LEAD_FOOT_YAW
    rear_yaw = facing + mirror * REAR_FOOT_YAW
    if southpaw:
        return np.stack([rear, lead], axis=1), np.stack([rear_yaw, lead_yaw], axis=1)
    return np.stack([lead, rear], axis=1), np.stack([lead_yaw, rear_yaw], axis=1)


def _angle_diff(a: np.ndarray | float, b: np.ndarray | float) -> np.ndarray:
    return (np.asarray(a) - np.asarray(b) + np.pi) % (2 * np.pi) - np.pi


def step_feet(desired_xy: np.ndarray, desired_yaw: np.ndarray, fps: float, ankle_height_m: float) -> FeetTrack:
    """Turn desired feet (T, 2, 2) m / (T, 2) rad into planted-or-stepping ankle targets.

    A foot steps when its desired place drifts beyond a trigger distance or angle; it aims at where the stance
    will be at the end of the step plus a little lead, so steps keep up with steady motion.
    """
    T = desired_xy.shape[0]
    step_frames = max(2, int(round(STEP_DURATION_S * fps)))
    pos = desired_xy[0].copy()
    yaw = desired_yaw[0].copy()
    ankle = np.zeros((T, 2, 3))
    yaws = np.zeros((T, 2))
    planted = np.ones((T, 2), dtype=bool)
    t = 0
    while t < T:
        ankle[t, :, :2], ankle[t, :, 2], yaws[t] = pos, ankle_height_m, yaw
        err = np.linalg.norm(desired_xy[t] - pos, axis=-1) / STEP_TRIGGER_M
        err = np.maximum(err, np.abs(_angle_diff(desired_yaw[t], yaw)) / STEP_TRIGGER_RAD)
        if err.max() < 1.0 or t + step_frames >= T:
            t += 1
            continue
        foot = int(np.argmax(err))
        goal_t = min(T - 1, t + step_frames + step_frames // 3)
        goal_xy, goal_yaw = desired_xy[goal_t, foot], desired_yaw[goal_t, foot]
        start_xy, start_yaw = pos[foot].copy(), yaw[foot]
        dyaw = _angle_diff(goal_yaw, start_yaw)
        for k in range(1, step_frames + 1):
            s = float(min_jerk(np.asarray(k / step_frames)))
            ankle[t + k] = ankle[t]
            yaws[t + k] = yaws[t]
            ankle[t + k, foot, :2] = start_xy + s * (goal_xy - start_xy)
            ankle[t + k, foot, 2] = ankle_height_m + STEP_LIFT_M * np.sin(np.pi * k / step_frames)
            yaws[t + k, foot] = start_yaw + s * dyaw
            planted[t + k, foot] = False
        # the landing frame is the first planted one again
        planted[t + step_frames, foot] = True
        pos[foot], yaw[foot] = goal_xy, start_yaw + dyaw
        t += step_frames + 1
    return FeetTrack(ankle, yaws, planted)


def pair_layout(rng: np.random.Generator, t_s: np.ndarray, distance_m: np.ndarray, circling_radps: np.ndarray,
                ring_half_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Midpoint (T, 2) m and axis angle (T,) rad of the pair: boxer 0 at mid - d/2 u, boxer 1 at mid + d/2 u.

    The midpoint drifts on slow random sinusoids, kept well inside the ropes so both boxers stay in the ring.
    """
    dt = np.diff(t_s, prepend=t_s[0])
    theta = rng.uniform(-np.pi, np.pi) + np.cumsum(circling_radps * dt)
    freq = rng.uniform(0.05, 0.15, size=2)
    phase = rng.uniform(0, 2 * np.pi, size=2)
    amp = max(0.0, ring_half_m - 1.6)
    mid = amp * np.stack([np.sin(2 * np.pi * freq[0] * t_s + phase[0]),
                          np.sin(2 * np.pi * freq[1] * t_s + phase[1])], axis=-1)
    return mid, theta
