"""Procedural boxing motion for one or two boxers as SMPL parameters in the Z-up world.

``generate_motion`` writes a seeded script (director), lays out footwork, then solves each frame's pose by
kinematics: root and spine from the torso channels, legs by two-bone IK onto planted or stepping ankles, arms by
two-bone IK onto guard, punch and clinch targets. Fists are pulled back where they would pass into the opponent;
clinched boxers stand as far apart as their torsos' depth needs.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ringcap.errors import ConfigError
from ringcap.eval.physics import interpenetration_depth_mm
from ringcap.physics.humanoid import PersonBody, build_humanoids
from ringcap.physics.reference import SmplSequence, person_qpos
from ringcap.synth import balance
from ringcap.synth import kinematics as kin
from ringcap.synth.director import CLINCH_DISTANCE_M, Script, pair_distance, circling_rate, write_script
from ringcap.synth.footwork import CLINCH_STAGGER_M, FeetTrack, pair_layout, stance_feet, step_feet
from ringcap.synth.repertoire import DEFENCES, PUNCHES, Action, envelope

DEG = np.pi / 180.0
J = kin.J
PELVIS_BLADE = 35 * DEG
CHEST_BLADE = 22 * DEG
BASE_PELVIS_PITCH = 10 * DEG
BASE_CHEST_PITCH = 16 * DEG
FOOT_CLEARANCE_M = 0.16  # heel/toe points of the two boxers' feet stay this far apart
TOE_LENGTH_M = 0.17
LEG_REACH = 0.96  # fraction of straight-leg length at the deepest planted foot: knees softly bent
# Window of the pelvis's horizontal path over the feet's midpoint, which moves in pulses as one foot steps at a time.
# 0.15 s left pelvis accelerations of 0.9 g (median, demo01) that no pair of feet pushes: the physics humanoids
# tracking that truth needed a root residual of 26 % of body weight (median). 0.4 s: 0.25 g and 15 %.
PELVIS_SMOOTHING_S = 0.4
CLINCH_LEAN = 8 * DEG  # the chest leans into the opponent
# The chest bends sideways in a clinch so that the heads pass beside each other: at 10 deg they met head on once the
# chests stood apart (the physics stage's capsules 26-40 mm into each other), at 20 deg they clear.
CLINCH_SIDE_BEND = 20 * DEG
CANON_FWD, CANON_LEFT, CANON_UP = np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])

# Sphere radius (m) per SMPL24 joint for body-to-body proximity; the hands carry gloves.
JOINT_RADIUS_M = np.array([0.11, 0.09, 0.09, 0.12, 0.06, 0.06, 0.12, 0.05, 0.05, 0.12, 0.05, 0.05,
                           0.06, 0.07, 0.07, 0.10, 0.06, 0.06, 0.045, 0.045, 0.04, 0.04, 0.06, 0.06])
HAND_JOINTS = (J["left_hand"], J["right_hand"])
# Joints whose vertex-fitted capsules (BoxerShape.torso_ends) keep clinched boxers apart: the spheres above sit on
# the joints and miss the chest's depth in front of the spine (~0.18 m), so at CLINCH_DISTANCE_M the true chests
# passed ~7 cm into each other while the spheres barely touched.
TORSO_JOINTS = (J["pelvis"], J["spine1"], J["spine2"], J["spine3"], J["neck"], J["left_collar"], J["right_collar"],
                J["head"])
# Upper arm, forearm, palm and fingers of both arms: their capsules keep clinched arms out of the opponent
ARM_JOINTS = (J["left_shoulder"], J["left_elbow"], J["left_wrist"], J["left_hand"], J["right_shoulder"],
              J["right_elbow"], J["right_wrist"], J["right_hand"])
CLINCH_CONTACT_M = 0.005  # overlap of the torso capsules a clinch settles at: the chests touch
TARGET_JOINT = {"head": J["head"], "body": J["spine1"]}
# Clinch tie-up: (torso joint whose capsule the glove wraps, rise along my chest's up, m) for [left, right] hand
WRAP_LEVELS = (("spine2", 0.0), ("spine3", 0.05))
WRAP_ANGLE = 40 * DEG  # from straight behind the opponent's chest toward the flank
ARM_SAMPLES = (0.0, 0.25, 0.5, 0.75, 1.0)  # fractions along each arm capsule sampled for contact
ARM_CLEARANCE_M = 0.015  # extra gap kept, for the mesh-fitted capsules' differences from these
CLINCH_ARM_SMOOTH_S = 0.2


@dataclass(frozen=True)
class BoxerShape:
    """A boxer's body: ``betas`` (S,), ``rest_joints`` (24, 3) m canonical frame, ``ankle_height_m`` above the sole,
    ``southpaw`` stance; ``torso_ends`` (K, 2, 3) m capsule end points relative to the K ``TORSO_JOINTS`` (canonical
    frame) and their ``torso_radii`` (K,) m (``bodies.part_capsules``); ``arm_ends`` (8, 2, 3) m / ``arm_radii``
    (8,) m the same for the ``ARM_JOINTS`` (empty: no arm contact in clinches); ``humanoid`` the physics stage's
    capsule body of these betas, on which the weight shift (:mod:`ringcap.synth.balance`) balances him."""

    betas: np.ndarray
    rest_joints: np.ndarray
    ankle_height_m: float
    southpaw: bool
    torso_ends: np.ndarray
    torso_radii: np.ndarray
    arm_ends: np.ndarray = field(default_factory=lambda: np.zeros((0, 2, 3)))
    arm_radii: np.ndarray = field(default_factory=lambda: np.zeros(0))
    humanoid: PersonBody | None = None  # the physics body of this shape, for the weight shift (None: none)


@dataclass(frozen=True)
class BoxerMotion:
    """One boxer over T frames: SMPL ``global_orient`` (T, 3), ``body_pose`` (T, 23, 3) axis-angle rad, ``transl``
    (T, 3) m; ``joints`` (T, 24, 3) m world; ``planted`` (T, 2) bool [left, right] foot; ``action`` (T,) str."""

    shape: BoxerShape
    global_orient: np.ndarray
    body_pose: np.ndarray
    transl: np.ndarray
    joints: np.ndarray
    planted: np.ndarray
    action: np.ndarray


@dataclass(frozen=True)
class BoutMotion:
    fps: float
    boxers: tuple[BoxerMotion, ...]
    clinch: np.ndarray  # (T,) bool
    actions: tuple[Action, ...]
    script: Script

    @property
    def n_frames(self) -> int:
        return int(self.clinch.shape[0])


@dataclass
class _Channels:
    twist: np.ndarray
    lean: np.ndarray
    side: np.ndarray
    crouch: np.ndarray
    shift: np.ndarray
    block: np.ndarray
    clinch: np.ndarray


def _channels(t: np.ndarray, actions: list[Action], mirror: float) -> _Channels:
    z = lambda: np.zeros_like(t)  # noqa: E731
    ch = _Channels(z(), z(), z(), z(), z(), z(), z())
    for a in actions:
        if a.kind in PUNCHES:
            spec = PUNCHES[a.kind]
            env = envelope(t, a.start_s, a.peak_s, a.peak_s + spec.hold_s, a.end_s)
            sign = mirror if spec.hand == "rear" else -mirror
            ch.twist += sign * spec.twist * env
            ch.lean += spec.lean * env
            ch.shift += spec.shift_m * env
            if spec.path == "uppercut":  # dip before, rise through the punch
                ch.crouch += spec.crouch_m * envelope(t, a.start_s - 0.12, a.start_s + 0.06, a.start_s + 0.06, a.peak_s)
            else:
                ch.crouch += spec.crouch_m * env
        elif a.kind in DEFENCES:
            _, twist, lean, side, crouch, block = DEFENCES[a.kind]
            env = envelope(t, a.start_s, a.peak_s, a.peak_s, a.end_s)
            if a.kind == "roll":  # U-shaped: bend one way, dip, come up on the other side
                phase = np.clip((t - a.start_s) / (a.end_s - a.start_s), 0, 1)
                ch.side += a.side * side * np.cos(np.pi * phase) * env
            else:
                ch.side += a.side * side * env
            ch.twist += a.side * twist * env
            ch.lean += lean * env
            ch.crouch += crouch * env
            ch.block += block * env
        elif a.kind == "clinch":
            ch.clinch = np.maximum(ch.clinch, envelope(t, a.start_s, a.peak_s, a.end_s - 0.5, a.end_s))
    ch.lean += CLINCH_LEAN * ch.clinch
    ch.side += CLINCH_SIDE_BEND * ch.clinch  # heads pass beside each other
    return ch


def _smooth(x: np.ndarray, fps: float, seconds: float) -> np.ndarray:
    n = max(1, int(round(seconds * fps)) | 1)
    if n <= 1:
        return x
    k = np.hanning(n + 2)[1:-1]
    k /= k.sum()
    pad = [(n, n)] + [(0, 0)] * (x.ndim - 1)
    xp = np.pad(x, pad, mode="edge")
    out = np.apply_along_axis(lambda v: np.convolve(v, k, mode="same"), 0, xp)
    return out[n:-n]


@dataclass
class _Solve:
    """Per-boxer solver state: global joint rotations (T, 24, 3, 3) and pelvis (T, 3)."""

    shape: BoxerShape
    glob: np.ndarray
    pelvis: np.ndarray
    feet: FeetTrack
    facing: np.ndarray
    ch: _Channels
    mirror: float
    arm_length_m: tuple[float, float]
    targets: np.ndarray = field(default_factory=lambda: np.zeros((0, 2, 3)))  # (T, 2, 3) m hand targets, set later
    poles: np.ndarray = field(default_factory=lambda: np.zeros((0, 2, 3)))  # (T, 2, 3) elbow pole directions

    def fk(self) -> tuple[np.ndarray, np.ndarray]:
        local = kin.global_to_local(self.glob)
        return kin.forward_kinematics(self.shape.rest_joints, local, self.pelvis - self.shape.rest_joints[0])


def _body_and_legs(shape: BoxerShape, facing: np.ndarray, feet: FeetTrack, ch: _Channels, fps: float,
                   mirror: float, balance: np.ndarray | None = None) -> _Solve:
    """Pelvis, spine, head and legs over the feet; ``balance`` (T, 2) m moves the pelvis horizontally (the weight
    shift that keeps the centre of pressure under the feet, :mod:`ringcap.synth.balance`)."""
    rest = shape.rest_joints
    T = facing.shape[0]
    pelvis_yaw = facing - mirror * PELVIS_BLADE * (1 - ch.clinch) + 0.35 * ch.twist
    g_root = kin.upright_orient(pelvis_yaw) @ kin.axis_angle_matrix(CANON_LEFT, BASE_PELVIS_PITCH + 0.3 * ch.lean)
    fwd = np.stack([np.cos(facing), np.sin(facing), np.zeros(T)], axis=-1)
    pelvis = np.zeros((T, 3))
    pelvis[:, :2] = (_smooth(feet.ankle_m[:, :, :2].mean(axis=1), fps, PELVIS_SMOOTHING_S)
                     + (ch.shift[:, None] * fwd)[:, :2])
    if ch.clinch.any():  # the feet's clinch stagger (footwork.CLINCH_STAGGER_M) leaves the body square to the opponent
        lateral = np.stack([-np.sin(facing), np.cos(facing)], axis=-1)
        pelvis[:, :2] -= CLINCH_STAGGER_M * _smooth(ch.clinch, fps, PELVIS_SMOOTHING_S)[:, None] * lateral
    if balance is not None:
        pelvis[:, :2] += balance
    # height: the highest pelvis that keeps both ankles within LEG_REACH of the straight leg
    legs = ((J["left_hip"], J["left_knee"], J["left_ankle"]), (J["right_hip"], J["right_knee"], J["right_ankle"]))
    z_bound = np.full(T, np.inf)
    z_safe = np.full(T, np.inf)
    for side, (h, k, a) in enumerate(legs):
        length = np.linalg.norm(rest[k] - rest[h]) + np.linalg.norm(rest[a] - rest[k])
        hip_off = g_root @ (rest[h] - rest[0])
        dh = np.linalg.norm(pelvis[:, :2] + hip_off[:, :2] - feet.ankle_m[:, side, :2], axis=-1)
        for frac, bound in ((LEG_REACH, z_bound), (0.985, z_safe)):
            dz = np.sqrt(np.maximum((frac * length) ** 2 - dh**2, 0.0))
            np.minimum(bound, feet.ankle_m[:, side, 2] + dz - hip_off[:, 2], out=bound)
    pelvis[:, 2] = np.minimum(_smooth(z_bound, fps, 0.3), z_safe) - ch.crouch
    glob = np.tile(np.eye(3), (T, 24, 1, 1))
    glob[:, 0] = g_root
    chest_yaw = facing - mirror * CHEST_BLADE * (1 - ch.clinch) + ch.twist
    g_chest = (kin.upright_orient(chest_yaw) @ kin.axis_angle_matrix(CANON_LEFT, BASE_CHEST_PITCH + ch.lean)
               @ kin.axis_angle_matrix(CANON_FWD, -ch.side))
    third = kin.fractional_rotation(np.swapaxes(g_root, -1, -2) @ g_chest, 1 / 3)
    glob[:, J["spine1"]] = g_root @ third
    glob[:, J["spine2"]] = glob[:, J["spine1"]] @ third
    glob[:, J["spine3"]] = g_chest
    for name in ("neck", "left_collar", "right_collar", "left_shoulder", "right_shoulder", "left_elbow",
                 "right_elbow", "left_wrist", "right_wrist", "left_hand", "right_hand"):
        glob[:, J[name]] = g_chest
    g_head = kin.upright_orient(facing + 0.3 * ch.twist) @ kin.axis_angle_matrix(CANON_LEFT, 6 * DEG + 0.3 * ch.lean)
    g_head = g_head @ kin.axis_angle_matrix(CANON_FWD, -0.5 * ch.side)
    glob[:, J["neck"]] = g_chest @ kin.fractional_rotation(np.swapaxes(g_chest, -1, -2) @ g_head, 0.5)
    glob[:, J["head"]] = g_head
    arms = [np.linalg.norm(rest[J[f"{s}_elbow"]] - rest[J[f"{s}_shoulder"]])
            + np.linalg.norm(rest[J[f"{s}_hand"]] - rest[J[f"{s}_elbow"]]) for s in ("left", "right")]
    solve = _Solve(shape, glob, pelvis, feet, facing, ch, mirror, (float(arms[0]), float(arms[1])))
    joints, _ = solve.fk()
    for side, (h, k, a) in enumerate(legs):
        foot_fwd = np.stack([np.cos(feet.yaw[:, side]), np.sin(feet.yaw[:, side]), np.zeros(T)], axis=-1)
        pole = foot_fwd + 0.5 * fwd
        mid, end = kin.two_bone_ik(joints[:, h], feet.ankle_m[:, side], pole, float(np.linalg.norm(rest[k] - rest[h])),
                                   float(np.linalg.norm(rest[a] - rest[k])))
        upper, lower = kin.limb_rotations(rest, (h, k, a), mid, end, joints[:, h], -CANON_FWD)
        glob[:, h], glob[:, k] = upper, lower
        g_ankle = kin.upright_orient(feet.yaw[:, side])
        glob[:, a] = g_ankle
        glob[:, J["left_foot"] if side == 0 else J["right_foot"]] = g_ankle
    return solve


def _chest_frame(glob: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    g = glob[:, J["spine3"]]
    return g @ CANON_FWD, g @ CANON_LEFT, g @ CANON_UP


def _arm_targets(me: _Solve, joints: np.ndarray, other: np.ndarray | None, actions: list[Action], t: np.ndarray,
                 opponent: _Solve | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Hand targets (T, 2, 3) m and elbow poles (T, 2, 3) [left, right] from guard, punches and clinch; ``other``
    (T, 24, 3) m the opponent's joints before its arms are solved, ``opponent`` its solve (for the clinch)."""
    fwd, left, up = _chest_frame(me.glob)
    neck = joints[:, J["neck"]]
    m = me.mirror
    lead = 0 if m > 0 else 1  # hand index of the lead hand (left for orthodox)
    targets = np.zeros((joints.shape[0], 2, 3))
    poles = np.zeros_like(targets)
    block = me.ch.block[:, None]
    for hand in (0, 1):
        lateral = 1.0 if hand == 0 else -1.0  # +left for the left hand
        is_lead = hand == lead
        guard = (np.array([0.30, 0.10, 0.0]) if is_lead else np.array([0.24, 0.10, 0.07])) * [1, lateral, 1]
        high = np.array([0.20, 0.085 * lateral, 0.15])
        local = (1 - block) * guard + block * high
        targets[:, hand] = neck + local[:, :1] * fwd + local[:, 1:2] * left + local[:, 2:3] * up
        poles[:, hand] = -0.35 * fwd + 0.45 * lateral * left - up
    facing_fwd = np.stack([np.cos(me.facing), np.sin(me.facing), np.zeros_like(me.facing)], axis=-1)
    for a in actions:
        if a.kind not in PUNCHES:
            continue
        spec = PUNCHES[a.kind]
        hand = lead if spec.hand == "lead" else 1 - lead
        lateral = 1.0 if hand == 0 else -1.0
        k0 = int(np.clip(np.searchsorted(t, a.start_s), 0, len(t) - 1))
        shoulder = joints[k0, J["left_shoulder"] if hand == 0 else J["right_shoulder"]]
        if other is not None:
            tj = TARGET_JOINT[spec.target]
            goal = other[k0, tj]
            approach = goal - shoulder
            if spec.path == "hook":
                approach = approach / np.linalg.norm(approach) - 1.2 * lateral * left[k0]
            contact = JOINT_RADIUS_M[tj] + JOINT_RADIUS_M[HAND_JOINTS[0]] - 0.01
            goal = goal - contact * approach / np.linalg.norm(approach)
        else:
            height = 0.0 if spec.target == "head" else -0.4
            goal = shoulder + 0.9 * facing_fwd[k0] + np.array([0.0, 0.0, height])
        k1 = int(np.clip(np.searchsorted(t, a.peak_s), 0, len(t) - 1))
        shoulder_peak = joints[k1, J["left_shoulder"] if hand == 0 else J["right_shoulder"]]
        reach = 0.97 * me.arm_length_m[hand]
        offset = goal - shoulder_peak
        if np.linalg.norm(offset) > reach:  # out of reach: the punch falls short at full extension
            goal = shoulder_peak + reach * offset / np.linalg.norm(offset)
        arc = {"straight": 0.0 * up, "hook": lateral * left, "uppercut": -up}[spec.path] * spec.arc_m
        w = _calibrated_blend(t, targets[:, hand], goal, arc, a, spec.hold_s)[:, None]
        targets[:, hand] = (1 - w) * targets[:, hand] + w * goal + np.sin(np.pi * w) * arc
        punch_pole = {"straight": -0.2 * fwd + 0.4 * lateral * left - up,
                      "hook": lateral * left + 0.3 * up - 0.3 * fwd,
                      "uppercut": -up + 0.3 * fwd}[spec.path]
        poles[:, hand] = (1 - w) * poles[:, hand] + w * punch_pole
    if opponent is not None and me.ch.clinch.any():
        c = me.ch.clinch[:, None]
        wrap, wrap_poles = _wrap_targets(left, up, opponent)
        for hand in (0, 1):
            targets[:, hand] = (1 - c) * targets[:, hand] + c * wrap[:, hand]
            poles[:, hand] = (1 - c) * poles[:, hand] + c * wrap_poles[:, hand]
    return targets, poles


def _wrap_targets(left: np.ndarray, up: np.ndarray, opponent: _Solve) -> tuple[np.ndarray, np.ndarray]:
    """Clinch hand targets (T, 2, 3) m and elbow poles (T, 2, 3) [left, right]: an over-under tie-up around the
    ``opponent``'s torso. My chest's ``left`` and ``up`` (T, 3) unit vectors.

    Each glove rests on the opponent's back just outside the chest capsule (its radius + the glove's), at the
    capsule's end on that side and turned WRAP_ANGLE from straight behind toward the flank, so the forearm lies
    along the flank rather than through it. The left arm hooks under (mid back, spine2), the right arm over (upper
    back, spine3): the side bend lowers the left shoulder, and the two boxers' arms on one side of the pair then
    stack, one boxer's under-hook below the other's over-hook. (The old targets, 0.14 m behind the opponent's
    spine3 at +-0.16 m, put the forearms ~10 cm into the flanks.)
    """
    joints, glob = opponent.fk()
    o_fwd, o_left = glob[:, J["spine3"]] @ CANON_FWD, glob[:, J["spine3"]] @ CANON_LEFT
    glove = JOINT_RADIUS_M[HAND_JOINTS[0]]
    targets = np.zeros((joints.shape[0], 2, 3))
    poles = np.zeros_like(targets)
    for hand, (level, rise) in enumerate(WRAP_LEVELS):
        lateral = 1.0 if hand == 0 else -1.0
        k = TORSO_JOINTS.index(J[level])
        ends = joints[:, J[level], None] + np.einsum("tab,pb->tpa", glob[:, J[level]], opponent.shape.torso_ends[k])
        side = -lateral  # my left glove goes round the opponent's right side
        end = ends[:, 0] if side * (opponent.shape.torso_ends[k, 0, 0] - opponent.shape.torso_ends[k, 1, 0]) > 0 \
            else ends[:, 1]
        out = -np.cos(WRAP_ANGLE) * o_fwd + np.sin(WRAP_ANGLE) * side * o_left
        targets[:, hand] = end + (opponent.shape.torso_radii[k] + glove) * out + rise * up
        poles[:, hand] = lateral * left - 0.5 * up
    return targets, poles


def _calibrated_blend(t: np.ndarray, start: np.ndarray, goal: np.ndarray, arc: np.ndarray, a: Action,
                      hold_s: float, step_s: float = 0.002) -> np.ndarray:
    """(T,) blend weight of a punch whose fist path (guard ``start`` (T, 3) -> ``goal`` (3,), bulging by ``arc``
    (T, 3)) peaks at the planned speed: the extension time is fitted on a fine time grid, since the body's own
    motion and the arc both add to the fist's speed."""
    fine = np.arange(a.start_s, a.peak_s + step_s, step_s)
    start_f = np.stack([np.interp(fine, t, start[:, i]) for i in range(3)], axis=-1)
    arc_f = np.stack([np.interp(fine, t, arc[:, i]) for i in range(3)], axis=-1)
    distance = float(np.linalg.norm(goal - start_f[0]))
    extend = float(np.clip(1.875 * distance / a.peak_speed_mps, 0.06, 0.2))
    for _ in range(4):
        w = envelope(fine, a.peak_s - extend, a.peak_s, a.peak_s + hold_s, a.end_s)[:, None]
        w[-1] = 1.0
        path = (1 - w) * start_f + w * goal + np.sin(np.pi * w) * arc_f
        speed = float(np.max(np.linalg.norm(np.diff(path, axis=0), axis=-1)) / step_s)
        extend = float(np.clip(extend * speed / a.peak_speed_mps, 0.06, 0.2))
    return envelope(t, a.peak_s - extend, a.peak_s, a.peak_s + hold_s, a.end_s)


def _solve_arms(me: _Solve, targets: np.ndarray, poles: np.ndarray) -> None:
    rest = me.shape.rest_joints
    joints, _ = me.fk()
    arms = ((J["left_shoulder"], J["left_elbow"], J["left_hand"]), (J["right_shoulder"], J["right_elbow"],
                                                                      J["right_hand"]))
    for hand, (s, e, h) in enumerate(arms):
        mid, end = kin.two_bone_ik(joints[:, s], targets[:, hand], poles[:, hand],
                                   float(np.linalg.norm(rest[e] - rest[s])), float(np.linalg.norm(rest[h] - rest[e])))
        upper, lower = kin.limb_rotations(rest, (s, e, h), mid, end, joints[:, s], CANON_FWD)
        me.glob[:, s], me.glob[:, e] = upper, lower
        me.glob[:, e + 2], me.glob[:, e + 4] = lower, lower  # wrist and hand follow the forearm


def penetration_m(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Joints of two boxers (T, 24, 3) m -> (T, 24, 24) overlap of their joint spheres, m (positive = overlap)."""
    dist = np.linalg.norm(a[:, :, None] - b[:, None], axis=-1)
    return JOINT_RADIUS_M[:, None] + JOINT_RADIUS_M[None] - dist


def generate_motion(shapes: tuple[BoxerShape, ...], seconds: float, fps: float, seed: int,
                    ring_half_m: float = 3.0) -> BoutMotion:
    """Seeded bout motion for one or two boxers over ``seconds`` at ``fps``."""
    if len(shapes) not in (1, 2):
        raise ConfigError(f"synth supports 1 or 2 boxers, got {len(shapes)}")
    if seconds <= 0 or fps <= 0:
        raise ConfigError(f"synth needs positive seconds and fps, got {seconds} s at {fps} fps")
    rng = np.random.default_rng(seed)
    n = len(shapes)
    T = max(2, int(round(seconds * fps)))
    t = np.arange(T) / fps
    script = write_script(rng, T / fps, n)
    dist, clinch = pair_distance(t, script.segments)
    mid, theta = pair_layout(rng, t, dist, circling_rate(rng, t, script.segments), ring_half_m)
    axis = np.stack([np.cos(theta), np.sin(theta)], axis=-1)
    channels = [_channels(t, [a for a in script.actions if a.person == p], -1.0 if s.southpaw else 1.0)
                for p, s in enumerate(shapes)]
    layout = _Layout(mid, axis, theta, clinch, fps)
    solves = _balanced_poses(shapes, channels, dist, layout, t, script)
    boxers = tuple(_finish(s, [a for a in script.actions if a.person == p], t) for p, s in enumerate(solves))
    return BoutMotion(float(fps), boxers, clinch, script.actions, script)


def _balanced_poses(shapes: tuple[BoxerShape, ...], channels: list[_Channels], dist: np.ndarray, layout: _Layout,
                    t: np.ndarray, script: Script) -> list[_Solve]:
    """:func:`_solve_poses` with each boxer's weight shift (:mod:`ringcap.synth.balance`): the pelvis moved so his
    centre of pressure stays under his feet. In a clinch the boxers lean on each other, so those frames ask for no
    shift. Shapes without a ``humanoid`` are solved unshifted."""
    solves = _solve_poses(shapes, channels, dist, layout, t, script)
    if any(shape.humanoid is None for shape in shapes):
        return solves
    models = [build_humanoids([shape.humanoid]) for shape in shapes]  # type: ignore[list-item]
    # a clinch and its break (they push off each other) are held up by the opponent: no shift there, faded in
    # and out over balance.CLINCH_FADE_S so the pelvis does not jump
    after = int(round(balance.BREAK_S * layout.fps))
    held = np.convolve(layout.clinch.astype(float), np.ones(after + 1), mode="full")[:len(t)] > 0
    free = _smooth((~held).astype(float), layout.fps, balance.CLINCH_FADE_S)[:, None]
    shifts = [np.zeros((len(t), 2)) for _ in shapes]
    for _ in range(balance.PASSES):
        for p, s in enumerate(solves):
            excess, height = balance.pressure_excess(models[p], _humanoid_qpos(s), layout.fps)
            excess[held] = 0.0
            shifts[p] = shifts[p] + free * balance.weight_shift(excess, height, layout.fps)
        solves = _solve_poses(shapes, channels, dist, layout, t, script, shifts)
    return solves


def _humanoid_qpos(s: _Solve) -> np.ndarray:
    """A solve's pose as the physics humanoid's (T, 70) qpos (world = floor frame, z up)."""
    rotvec, transl = _smpl_params(s)
    seq = SmplSequence(np.arange(len(rotvec)), np.arange(1), s.shape.betas[None], rotvec[None, :, 0],
                       rotvec[None, :, 1:], transl[None])
    return person_qpos(seq, 0, s.shape.humanoid)  # type: ignore[arg-type]


def _solve_poses(shapes: tuple[BoxerShape, ...], channels: list[_Channels], dist: np.ndarray, layout: _Layout,
                 t: np.ndarray, script: Script, balance: list[np.ndarray] | None = None) -> list[_Solve]:
    """Every boxer's whole pose over the bout: bodies and legs (clinches widened until the torsos touch), then the
    arms to their targets, hands kept apart; ``balance``: each boxer's (T, 2) m pelvis shift."""
    n, clinch = len(shapes), layout.clinch
    solves = _solve_bodies(shapes, channels, dist, layout, balance)
    if n == 2 and clinch.any():
        solves = _clinch_apart(shapes, channels, solves, layout, t, script, balance)
    base = [s.fk()[0] for s in solves]
    for p, s in enumerate(solves):
        other = base[1 - p] if n == 2 else None
        targets, poles = _arm_targets(s, base[p], other, [a for a in script.actions if a.person == p], t,
                                      solves[1 - p] if n == 2 else None)
        _solve_arms(s, targets, poles)
        s.targets, s.poles = targets, poles
    if n == 2:
        _separate_hands(solves, clinch)
        if clinch.any():
            _clinch_arms_clear(solves, layout.fps)
    return solves


@dataclass(frozen=True)
class _Layout:
    """Where the pair stands: midpoint ``mid`` (T, 2) m, pair axis ``axis`` (T, 2) unit and its angle ``theta``
    (T,) rad (boxer 0 at mid - d/2 axis), the ``clinch`` flag (T,) bool, at ``fps``."""

    mid: np.ndarray
    axis: np.ndarray
    theta: np.ndarray
    clinch: np.ndarray
    fps: float


def _solve_bodies(shapes: tuple[BoxerShape, ...], channels: list[_Channels], dist: np.ndarray, layout: _Layout,
                  balance: list[np.ndarray] | None = None) -> list[_Solve]:
    """Feet, root, spine, head and legs of each boxer at stance-centre distance ``dist`` (T,) m; the distance grows
    wherever the two boxers' feet would meet outside clinches."""
    n, fps, clinch = len(shapes), layout.fps, layout.clinch
    for _ in range(4):
        tracks = [_feet(shape, p, n, layout.mid, dist, layout.axis, layout.theta, fps, channels[p].clinch)
                  for p, shape in enumerate(shapes)]
        if n == 1:
            break
        deficit = np.maximum(FOOT_CLEARANCE_M - _feet_distance(tracks[0], tracks[1]), 0.0) * ~clinch
        if deficit.max() < 0.005:
            break
        grown = np.maximum.reduce([np.roll(deficit, k) for k in range(-int(fps // 2), int(fps // 2) + 1)])
        dist = dist + 1.5 * _smooth(grown, fps, 0.3)
    solves: list[_Solve] = []
    for p, shape in enumerate(shapes):
        facing = layout.theta if p == 0 else layout.theta + np.pi
        mirror = -1.0 if shape.southpaw else 1.0
        solves.append(_body_and_legs(shape, facing, tracks[p], channels[p], fps, mirror,
                                     None if balance is None else balance[p]))
    return solves


def _clinch_apart(shapes: tuple[BoxerShape, ...], channels: list[_Channels], solves: list[_Solve], layout: _Layout,
                  t: np.ndarray, script: Script, balance: list[np.ndarray] | None = None, passes: int = 4
                  ) -> list[_Solve]:
    """Widen the clinch distance (one for the pair: their chests' depth sets it) until the two torsos' capsules
    touch (``CLINCH_CONTACT_M``) instead of passing into each other; the solves at the widened distance. Only the
    clinch segments' distance changes, so a bout without clinches keeps its motion bit for bit."""
    clinch_m = CLINCH_DISTANCE_M
    for _ in range(passes):
        excess = float(_torso_overlap_m(solves[0], solves[1])[layout.clinch].max()) - CLINCH_CONTACT_M
        if excess < 0.002:
            break
        clinch_m += excess  # the chests face each other along the pair axis: a metre apart is a metre less overlap
        solves = _solve_bodies(shapes, channels, pair_distance(t, script.segments, clinch_m)[0], layout, balance)
    return solves


def _world_capsules(s: _Solve, which: tuple[int, ...], ends: np.ndarray) -> np.ndarray:
    """(T, K, 2, 3) m world end points of capsules whose ``ends`` (K, 2, 3) m sit in the frames of joints
    ``which`` (K,)."""
    joints, glob = s.fk()
    idx = list(which)
    return joints[:, idx, None] + np.einsum("tkab,kpb->tkpa", glob[:, idx], ends)


def _torso_capsules(s: _Solve) -> np.ndarray:
    """(T, K, 2, 3) m world end points of the boxer's ``TORSO_JOINTS`` capsules."""
    return _world_capsules(s, TORSO_JOINTS, s.shape.torso_ends)


def _torso_overlap_m(a: _Solve, b: _Solve) -> np.ndarray:
    """(T,) m deepest overlap of the two boxers' torso capsules (0 where they do not touch)."""
    depth_mm = interpenetration_depth_mm(_torso_capsules(a), a.shape.torso_radii, _torso_capsules(b),
                                         b.shape.torso_radii)
    return depth_mm / 1000.0


def _feet(shape: BoxerShape, p: int, n: int, mid: np.ndarray, dist: np.ndarray, axis: np.ndarray,
          theta: np.ndarray, fps: float, clinch: np.ndarray) -> FeetTrack:
    """Boxer p's stepping feet around its stance centre on the pair axis; ``clinch`` (T,) in [0, 1] squares the
    stance (left as the fighting stance, bit for bit, where the boxer never clinches)."""
    sign = -1.0 if p == 0 else 1.0
    centre = mid + (sign * 0.5 * dist[:, None] * axis if n == 2 else 0.0)
    facing = theta if p == 0 else theta + np.pi
    feet_xy, feet_yaw = stance_feet(centre, facing, shape.southpaw, clinch if clinch.any() else None)
    return step_feet(feet_xy, feet_yaw, fps, shape.ankle_height_m)


def _feet_distance(a: FeetTrack, b: FeetTrack) -> np.ndarray:
    """(T,) m: the smallest distance between any heel or toe point of boxer a and of boxer b."""
    def points(track: FeetTrack) -> np.ndarray:
        toe = track.ankle_m[..., :2] + TOE_LENGTH_M * np.stack([np.cos(track.yaw), np.sin(track.yaw)], axis=-1)
        return np.concatenate([track.ankle_m[..., :2], toe, 0.5 * (toe + track.ankle_m[..., :2])], axis=1)
    pa, pb = points(a), points(b)
    return np.linalg.norm(pa[:, :, None] - pb[:, None], axis=-1).min(axis=(1, 2))


def _separate_hands(solves: list[_Solve], clinch: np.ndarray, iterations: int = 8) -> None:
    """Pull a hand back toward its shoulder wherever its glove would pass into the other boxer (not in clinches)."""
    for _ in range(iterations):
        joints = [s.fk()[0] for s in solves]
        moved = False
        for p, s in enumerate(solves):
            pen = penetration_m(joints[p], joints[1 - p])
            for hand, hj in enumerate(HAND_JOINTS):
                rows = np.maximum(pen[:, hj].max(axis=1), pen[:, hj - 2].max(axis=1))  # glove and wrist
                bad = (rows > 0.012) & ~clinch
                if not bad.any():
                    continue
                shoulder = joints[p][:, J["left_shoulder"] + hand]
                back = shoulder - s.targets[:, hand]
                back /= np.maximum(np.linalg.norm(back, axis=-1, keepdims=True), 1e-9)
                s.targets[bad, hand] += (1.5 * rows[bad, None] + 0.005) * back[bad]
                moved = True
            _solve_arms(s, s.targets, s.poles)
        if not moved:
            return


def _arm_chain(s: _Solve) -> tuple[np.ndarray, np.ndarray]:
    """Points along both arms' capsules for clinch contact -> (T, 2, P, 3) m [left, right arm] and (P,) m radii:
    ``ARM_SAMPLES`` points per capsule (upper arm, forearm, palm, fingers), which carry the capsule's radius."""
    caps = _world_capsules(s, ARM_JOINTS, s.shape.arm_ends)  # (T, 8, 2, 3)
    f = np.asarray(ARM_SAMPLES)[None, None, :, None]
    pts = caps[:, :, :1] + f * (caps[:, :, 1:] - caps[:, :, :1])  # (T, 8, P1, 3)
    return pts.reshape(len(caps), 2, -1, 3), np.repeat(s.shape.arm_radii[:4], len(ARM_SAMPLES))


def _closest_on_segments(q: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Closest points on segments a-b (T, K, 3) to points q (T, P, 3) -> (T, P, K, 3) m."""
    ab = (b - a)[:, None]
    s = np.einsum("tpkc,tpkc->tpk", q[:, :, None] - a[:, None], ab) / np.maximum(np.einsum("tpkc,tpkc->tpk", ab, ab),
                                                                                  1e-12)
    return a[:, None] + np.clip(s, 0.0, 1.0)[..., None] * ab


def _clinch_arms_clear(solves: list[_Solve], fps: float, iterations: int = 24) -> None:
    """Move clinched hands' targets out of the opponent: each pass finds, per arm and frame, the arm point
    (``_arm_chain``) deepest in the opponent's torso capsules or arm segments and shifts that hand's target by the
    depth along the contact normal (half of it against an arm: both arms move). The accumulated shift is smoothed
    over CLINCH_ARM_SMOOTH_S so the arms do not jitter, and scaled by the clinch channel (zero outside)."""
    base = [s.targets.copy() for s in solves]
    shift = [np.zeros_like(b) for b in base]
    for _ in range(iterations):
        chains = [_arm_chain(s) for s in solves]
        worst = 0.0
        for p, s in enumerate(solves):
            o = solves[1 - p]
            arm_caps = _world_capsules(o, ARM_JOINTS, o.shape.arm_ends)
            caps = np.concatenate([_torso_capsules(o), arm_caps], axis=1)  # obstacles: the opponent's capsules
            seg_a, seg_b = caps[:, :, 0], caps[:, :, 1]
            rad_o = np.concatenate([o.shape.torso_radii, o.shape.arm_radii])
            # against an arm both boxers' arms move, half the depth each
            weight = np.concatenate([np.ones(len(o.shape.torso_radii)), np.full(len(ARM_JOINTS), 0.5)])
            c = s.ch.clinch
            for hand in (0, 1):
                pts, rad = chains[p][0][:, hand], chains[p][1]
                near = _closest_on_segments(pts, seg_a, seg_b)  # (T, P, K, 3)
                diff = pts[:, :, None] - near
                dist = np.linalg.norm(diff, axis=-1)
                depth = rad[None, :, None] + rad_o[None, None] - dist + ARM_CLEARANCE_M
                depth = depth * weight
                flat = depth.reshape(len(pts), -1)
                k = flat.argmax(axis=1)
                d = flat[np.arange(len(pts)), k]
                normal = (diff.reshape(len(pts), -1, 3)[np.arange(len(pts)), k]
                          / np.maximum(dist.reshape(len(pts), -1)[np.arange(len(pts)), k, None], 1e-9))
                push = np.where((d > 0) & (c > 0), d, 0.0)
                worst = max(worst, float(push.max()))
                shift[p][:, hand] += push[:, None] * normal
            s.targets = base[p] + c[:, None, None] * _smooth(shift[p], fps, CLINCH_ARM_SMOOTH_S)
            _solve_arms(s, s.targets, s.poles)
        if worst < 0.002:
            return


def _smpl_params(s: _Solve) -> tuple[np.ndarray, np.ndarray]:
    """A solve's SMPL pose: (T, 24, 3) rad axis-angle per joint (root first) and the (T, 3) m translation."""
    return kin.rotvec_from_matrix(kin.global_to_local(s.glob)), s.pelvis - s.shape.rest_joints[0]


def _finish(s: _Solve, actions: list[Action], t: np.ndarray) -> BoxerMotion:
    rotvec, transl = _smpl_params(s)
    joints, _ = s.fk()
    label = np.full(t.shape, "guard", dtype=object)
    for a in actions:
        label[(t >= a.start_s) & (t < a.end_s)] = a.kind
    stepping = ~s.feet.planted.all(axis=1)
    label[stepping & (label == "guard")] = "step"
    return BoxerMotion(s.shape, rotvec[:, 0], rotvec[:, 1:], transl, joints, s.feet.planted.copy(), label)
