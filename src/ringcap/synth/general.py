"""General (non-boxing) human motion as SMPL body poses: standing, walking, turning, bending, reaching, squatting,
arms overhead, sitting-like poses and a bystander's idle motion.

Motion is written in anatomical channels (flexion, abduction, twist per joint, degrees) and turned into the same
``body_pose`` (T, 23, 3) axis-angle the boxing generator produces (SMPL's local joint frames, canonical Y up,
facing +Z, the body's left on +X). A sequence is a chain of activities of 1.5-4 s, each a key posture drawn from
its ranges (plus a gait or sway cycle for walking and idling), cross-faded by minimum jerk, plus smooth random
noise per channel, and clipped to joint limits. It feeds the pose priors (:mod:`ringcap.training.train_priors`),
tests that judge a prior on motion outside the boxing repertoire, and the opt-in synthetic bout
``SynthSettings(repertoire="general")`` (:func:`general_bout_motion`: the people stand where two boxers would,
further apart, their feet on the floor).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.ndimage import gaussian_filter1d
from scipy.spatial.transform import Rotation

from ringcap.joints import SMPL24
from ringcap.synth import kinematics as kin
from ringcap.synth.motion import BoutMotion, BoxerMotion, BoxerShape, generate_motion
from ringcap.synth.repertoire import min_jerk

ACTIVITIES: tuple[str, ...] = ("stand", "walk", "turn", "bend", "reach", "squat", "overhead", "sit", "idle")
BLEND_S = 0.6  # cross-fade between consecutive activities
NOISE_DEG = 4.0  # sd of the smooth per-channel noise
NOISE_SMOOTHING_S = 0.35  # sd of the Gaussian that low-passes it over time

_SIDES = ("l", "r")
# Channels (degrees): spine/neck/head flex (forward +), side (lean to the body's left +), twist (turn left +);
# limbs per side: hip flex (thigh forward +), abd (outward +), twist (toes outward +), knee flex (+), ankle dorsi
# (+); collar elevation; shoulder elev (0 arm hanging, 90 sideways), flex (arm forward +), twist; elbow flex; wrist.
CHANNELS: tuple[str, ...] = (
    "spine_flex", "spine_side", "spine_twist", "neck_flex", "neck_twist", "head_flex",
    *(f"{s}_{c}" for s in _SIDES for c in ("hip_flex", "hip_abd", "hip_twist", "knee", "ankle", "collar",
                                          "sh_elev", "sh_flex", "sh_twist", "elbow", "wrist_flex", "wrist_dev")),
)
CH = {name: i for i, name in enumerate(CHANNELS)}
# Joint limits per channel, degrees (limbs: the same for both sides).
LIMITS: dict[str, tuple[float, float]] = {
    "spine_flex": (-30, 110), "spine_side": (-35, 35), "spine_twist": (-50, 50), "neck_flex": (-40, 50),
    "neck_twist": (-70, 70), "head_flex": (-30, 30), "hip_flex": (-25, 125), "hip_abd": (-15, 45),
    "hip_twist": (-35, 40), "knee": (0, 145), "ankle": (-35, 30), "collar": (-10, 25), "sh_elev": (-5, 175),
    "sh_flex": (-50, 175), "sh_twist": (-60, 60), "elbow": (0, 145), "wrist_flex": (-60, 60),
    "wrist_dev": (-25, 25),
}
SPINE_SHARE = (0.3, 0.35, 0.35)  # spine1, spine2, spine3 share of the spine channels

Ranges = dict[str, tuple[float, float]]


def _limit(name: str) -> tuple[float, float]:
    return LIMITS[name] if name in LIMITS else LIMITS[name[2:]]


def _both(**ranges: tuple[float, float]) -> Ranges:
    """Limb ranges for both sides: ``hip_flex=(a, b)`` -> l_hip_flex and r_hip_flex."""
    return {f"{s}_{k}": v for s in _SIDES for k, v in ranges.items()}


def _arms_down() -> Ranges:
    return _both(sh_elev=(4, 18), sh_flex=(-10, 15), elbow=(5, 30), sh_twist=(-15, 15))


# Key postures: channel -> (low, high) degrees, drawn once per activity (unlisted channels 0 plus noise).
POSTURES: dict[str, Callable[[np.random.Generator], Ranges]] = {
    "stand": lambda rng: {**_arms_down(), **_both(hip_flex=(-3, 8), knee=(0, 12), hip_abd=(0, 8))},
    "walk": lambda rng: {**_both(sh_elev=(5, 15), elbow=(10, 35)), "spine_flex": (0, 10)},
    "turn": lambda rng: {**_arms_down(), "spine_twist": (-45, 45), "neck_twist": (-60, 60),
                         **_both(hip_twist=(-25, 25), knee=(0, 20))},
    "bend": lambda rng: {"spine_flex": (30, 100), **_both(hip_flex=(20, 80), knee=(0, 35), sh_elev=(0, 15),
                                                          sh_flex=(30, 100), elbow=(0, 30)),
                         "neck_flex": (-30, 10)},
    "reach": lambda rng: {**_arms_down(), f"{rng.choice(_SIDES)}_sh_flex": (50, 165),
                          f"{rng.choice(_SIDES)}_sh_elev": (20, 110), "spine_twist": (-30, 30),
                          "spine_side": (-20, 20), "spine_flex": (-10, 35), **_both(ankle=(-25, 5))},
    "squat": lambda rng: {**_both(hip_flex=(70, 120), knee=(80, 140), ankle=(10, 30), hip_abd=(5, 30),
                                  hip_twist=(0, 30), sh_flex=(0, 90), elbow=(10, 90), sh_elev=(5, 30)),
                          "spine_flex": (10, 45)},
    "overhead": lambda rng: {**_both(sh_elev=(100, 170), sh_flex=(0, 60), elbow=(0, 70), collar=(5, 20)),
                             "spine_flex": (-20, 5), "neck_flex": (-35, 0)},
    "sit": lambda rng: {**_both(hip_flex=(70, 100), knee=(70, 110), hip_abd=(0, 20), sh_flex=(5, 45),
                                elbow=(40, 100), sh_elev=(5, 20)), "spine_flex": (-5, 30)},
    "idle": lambda rng: _idle_posture(rng),
}


def _idle_posture(rng: np.random.Generator) -> Ranges:
    """A bystander: arms crossed, hands on hips, behind the back or hanging; weight on one leg."""
    arms = rng.integers(4)
    if arms == 0:  # crossed
        out = _both(sh_flex=(20, 45), sh_elev=(10, 25), elbow=(100, 135), sh_twist=(-50, -25))
    elif arms == 1:  # hands on hips
        out = _both(sh_elev=(30, 55), sh_flex=(-15, 5), elbow=(80, 115), sh_twist=(-30, 0))
    elif arms == 2:  # behind the back
        out = _both(sh_flex=(-45, -20), sh_elev=(5, 20), elbow=(40, 90), sh_twist=(-40, -10))
    else:
        out = _arms_down()
    side = rng.choice(_SIDES)
    out |= {f"{side}_knee": (8, 25), f"{side}_hip_flex": (3, 15), f"{side}_hip_abd": (-5, 5), "neck_twist": (-40, 40),
            "spine_side": (-8, 8)}
    return out


def _walk_cycle(t_s: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """(T,) s -> (T, C) degrees: a gait (hips, knees, ankles, counter-swinging arms, pelvis-led trunk twist)."""
    cadence_hz = rng.uniform(0.75, 1.05)  # strides per second
    amp = rng.uniform(18, 30)
    phase = 2 * np.pi * cadence_hz * t_s + rng.uniform(0, 2 * np.pi)
    out = np.zeros((len(t_s), len(CHANNELS)))
    for side, shift in (("l", 0.0), ("r", np.pi)):
        p = phase + shift
        out[:, CH[f"{side}_hip_flex"]] = amp * np.sin(p) + 5
        out[:, CH[f"{side}_knee"]] = 5 + 55 * np.clip(np.sin(p + 1.2), 0, None) ** 2
        out[:, CH[f"{side}_ankle"]] = 10 * np.sin(p - 0.6)
        out[:, CH[f"{side}_sh_flex"]] = -0.8 * amp * np.sin(p)
    out[:, CH["spine_twist"]] = 6 * np.sin(phase)
    return out


def _idle_sway(t_s: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """(T,) s -> (T, C) degrees: slow weight shifts and looking around."""
    out = np.zeros((len(t_s), len(CHANNELS)))
    f = rng.uniform(0.15, 0.4)
    p = 2 * np.pi * f * t_s + rng.uniform(0, 2 * np.pi)
    out[:, CH["spine_side"]] = 3 * np.sin(p)
    out[:, CH["l_hip_abd"]] = 3 * np.sin(p)
    out[:, CH["r_hip_abd"]] = -3 * np.sin(p)
    out[:, CH["neck_twist"]] = 25 * np.sin(0.7 * p + 1.0)
    return out


def general_channels(n_frames: int, fps: float, rng: np.random.Generator,
                     activities: tuple[str, ...] = ACTIVITIES) -> tuple[np.ndarray, np.ndarray]:
    """Channel trajectories of one person: (T, C) degrees (clipped to LIMITS) and (T,) activity labels."""
    if n_frames < 1 or not fps > 0:
        raise ValueError(f"general motion needs n_frames >= 1 and fps > 0, got {n_frames}, {fps}")
    t_s = np.arange(n_frames) / fps
    keys: list[tuple[float, np.ndarray, str]] = []  # (start s, key posture (C,), activity)
    start = 0.0
    while start < t_s[-1] + 1e-9 or not keys:
        kind = str(rng.choice(activities))
        key = np.zeros(len(CHANNELS))
        for name, (lo, hi) in POSTURES[kind](rng).items():
            key[CH[name]] = rng.uniform(lo, hi)
        keys.append((start, key, kind))
        start += rng.uniform(1.5, 4.0)
    out = np.zeros((n_frames, len(CHANNELS)))
    label = np.empty(n_frames, dtype=object)
    for i, (s0, key, kind) in enumerate(keys):
        s1 = keys[i + 1][0] if i + 1 < len(keys) else np.inf
        rise = min_jerk((t_s - s0) / BLEND_S) if i else np.ones(n_frames)
        fall = 1.0 - min_jerk((t_s - s1) / BLEND_S) if np.isfinite(s1) else np.ones(n_frames)
        weight = np.where(t_s < s1, rise, fall) * (t_s >= s0)
        part = np.broadcast_to(key, out.shape).copy()
        if kind == "walk":
            part += _walk_cycle(t_s, rng)
        elif kind == "idle":
            part += _idle_sway(t_s, rng)
        out += weight[:, None] * part
        label[(t_s >= s0) & (t_s < s1)] = kind
    noise = rng.normal(0.0, 1.0, out.shape)
    noise = gaussian_filter1d(noise, NOISE_SMOOTHING_S * fps, axis=0, mode="nearest")
    noise *= NOISE_DEG / max(float(noise.std()), 1e-9)
    out += noise
    lower = np.array([_limit(n)[0] for n in CHANNELS])
    upper = np.array([_limit(n)[1] for n in CHANNELS])
    return np.clip(out, lower, upper), label


def channels_to_body_pose(channels: np.ndarray) -> np.ndarray:
    """(T, C) degrees -> SMPL body_pose (T, 23, 3) axis-angle rad (joints 1..23 of SMPL24, local frames)."""
    c = np.radians(channels)
    T = len(c)
    # Per joint (x, y, z) angles of the extrinsic 'zxy' rotation: abduct about z, then flex about x, then twist.
    xyz = np.zeros((T, 24, 3))
    j = {name: i for i, name in enumerate(SMPL24)}
    for k, share in zip(("spine1", "spine2", "spine3"), SPINE_SHARE):
        xyz[:, j[k]] = share * np.stack([c[:, CH["spine_flex"]], c[:, CH["spine_twist"]],
                                         -c[:, CH["spine_side"]]], -1)
    xyz[:, j["neck"]] = np.stack([c[:, CH["neck_flex"]], 0.5 * c[:, CH["neck_twist"]], np.zeros(T)], -1)
    xyz[:, j["head"]] = np.stack([c[:, CH["head_flex"]], 0.5 * c[:, CH["neck_twist"]], np.zeros(T)], -1)
    for s, name, sign in (("l", "left", 1.0), ("r", "right", -1.0)):
        g = lambda ch: c[:, CH[f"{s}_{ch}"]]  # noqa: E731
        xyz[:, j[f"{name}_hip"]] = np.stack([-g("hip_flex"), sign * g("hip_twist"), sign * g("hip_abd")], -1)
        xyz[:, j[f"{name}_knee"]] = np.stack([g("knee"), np.zeros(T), np.zeros(T)], -1)
        xyz[:, j[f"{name}_ankle"]] = np.stack([-g("ankle"), np.zeros(T), np.zeros(T)], -1)
        xyz[:, j[f"{name}_collar"]] = np.stack([np.zeros(T), np.zeros(T), sign * g("collar")], -1)
        # Arm along +-X at rest: elevation 0 hangs it (z = -+90 deg), flex then swings it forward about x.
        xyz[:, j[f"{name}_shoulder"]] = np.stack([-g("sh_flex"), sign * g("sh_twist"),
                                                  sign * (g("sh_elev") - np.pi / 2)], -1)
        xyz[:, j[f"{name}_elbow"]] = np.stack([np.zeros(T), -sign * g("elbow"), np.zeros(T)], -1)
        xyz[:, j[f"{name}_wrist"]] = np.stack([np.zeros(T), -sign * g("wrist_flex"), g("wrist_dev")], -1)
    # Extrinsic z, then x, then y: scipy 'zxy' takes the angles in that order.
    rot = Rotation.from_euler("zxy", xyz[:, 1:].reshape(-1, 3)[:, [2, 0, 1]])
    return rot.as_rotvec().reshape(T, 23, 3)


def general_people(seconds: float, fps: float, seed: int, n_people: int = 1,
                   activities: tuple[str, ...] = ACTIVITIES) -> list[tuple[np.ndarray, np.ndarray]]:
    """Seeded general motion: per person a (T, 23, 3) rad body_pose and (T,) activity labels, T = round(seconds *
    fps)."""
    rng = np.random.default_rng([seed, 16])
    n_frames = max(1, int(round(seconds * fps)))
    out = []
    for _ in range(n_people):
        channels, label = general_channels(n_frames, fps, rng, activities)
        out.append((channels_to_body_pose(channels), label.astype(str)))
    return out


def general_body_poses(seconds: float, fps: float, seed: int, n_people: int = 1,
                       activities: tuple[str, ...] = ACTIVITIES) -> list[np.ndarray]:
    """Seeded general motion: one (T, 23, 3) rad body_pose per person (see :func:`general_people`)."""
    return [pose for pose, _ in general_people(seconds, fps, seed, n_people, activities)]


SPREAD = 1.6  # the people's distance from their midpoint, times the boxers' (bends and squats stay clear)
FOOT_DOWN_M = 0.03  # an ankle this close to its standing height counts as planted (the places glide)


def general_bout_motion(shapes: tuple[BoxerShape, ...], seconds: float, fps: float, seed: int) -> BoutMotion:
    """A bout of general motion for ``shapes``: each person's place and heading follow the boxing generator's for
    the same seed (slowed: the ring path low-passed over 1 s, spread SPREAD x from the pair's midpoint), the body
    pose is :func:`general_body_poses`, the lowest ankle ``ankle_height_m`` above the floor z = 0. No clinch."""
    boxing = generate_motion(shapes, seconds, fps, seed)
    moves = general_people(seconds, fps, seed, n_people=len(shapes))
    T = boxing.n_frames
    centre = np.mean([b.transl for b in boxing.boxers], axis=0)
    people = []
    for shape, box, (pose, label) in zip(shapes, boxing.boxers, moves):
        pose, label = pose[:T], label[:T]
        fwd = kin.matrix_from_rotvec(box.global_orient)[:, :, 2]  # canonical +Z in the world
        yaw = gaussian_filter1d(np.unwrap(np.arctan2(fwd[:, 1], fwd[:, 0])), fps, mode="nearest")
        orient = kin.rotvec_from_matrix(kin.upright_orient(yaw))
        xy = gaussian_filter1d(centre[:, :2] + SPREAD * (box.transl[:, :2] - centre[:, :2]), fps, axis=0,
                               mode="nearest")
        local = kin.matrix_from_rotvec(np.concatenate([orient[:, None], pose], axis=1))
        joints, _ = kin.forward_kinematics(shape.rest_joints, local, np.zeros((T, 3)))
        ankles = joints[:, [kin.J["left_ankle"], kin.J["right_ankle"]]]
        transl = np.zeros((T, 3))
        transl[:, :2] = xy
        transl[:, 2] = shape.ankle_height_m - ankles[:, :, 2].min(axis=1)
        joints = joints + transl[:, None]
        planted = joints[:, [kin.J["left_ankle"], kin.J["right_ankle"]], 2] < shape.ankle_height_m + FOOT_DOWN_M
        people.append(BoxerMotion(shape, orient, pose, transl, joints, planted, label))
    return BoutMotion(float(fps), tuple(people), np.zeros(T, dtype=bool), (), boxing.script)
