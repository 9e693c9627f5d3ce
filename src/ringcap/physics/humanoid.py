"""Physics body model generator: K MuJoCo humanoids built in code (``mujoco.MjSpec``) from each person's shape.

Each person is a tree of bodies on the SMPL-24 joint tree, one body per SMPL joint, built in SMPL's canonical frame
(Y up, facing +Z; body frames aligned with it in the rest T-pose), with its origin at the rest joint
``rest_joints(data, betas)`` -- so a body's orientation relative to its parent *is* the SMPL local rotation, and
the root's free-joint quaternion *is* ``global_orient`` (canonical -> Z-up world).

Coordinates, against the poster's dimensions:

* ``q``: the poster's q in R^{63K} are minimal joint-rotation coordinates. Here each of the 21 actuated joints (SMPL
  1..21; the hands 22, 23 are welded to the wrists: their rotation carries no dynamics worth simulating in gloves)
  has a *hinge triplet*, 3 hinges composing an intrinsic Euler rotation (order ``EULER_ORDER``: the bone's twist axis
  in the middle, far from gimbal lock) -> 63 angles per person, exactly the poster's 63; plus the free root
  (3 position + 4 quaternion), so ``nq = 70 K``.
* ``v``: 63 hinge rates + 6 root rates -> ``nv = 69 K`` (the poster's 62K does not match 63 rotational
  coordinates; we keep the full free-root velocity).
* ``p``: the 23 non-root SMPL joints relative to the root body frame, plus root position and orientation in the
  world (the position cost needs the root to keep the humanoid upright) -- the poster's p in R^{21K} counts 21 joints.
* ``u``: a position actuator per hinge (``u`` = target angle, rad; gains by joint group) and 6 weak residual
  actuators on the root (force in the world frame, torque in the root frame; ``ctrl`` in [-1, 1] of their bound)
  -> ``nu = 69 K``.

Geometry: a capsule per body (a box for the ankle and toe bodies: flat soles stand, and a capsule's round bottom
would sit below the sole), fitted to the vertices the skinning weights assign to that joint (principal axis,
radius a percentile of the vertices' distances from it); masses from capsule volume x density (about 1000 kg/m^3).
Contacts: the floor (contype bit 0) touches everyone; person k has its own bit k+1 and collides with the floor and
the other persons only -- self-collision is deliberately excluded (overlapping capsules at the joints would fight
the tracking and the reference already keeps the limbs apart). Person geoms have ``margin = gap = eps`` so pairs
closer than ``eps`` appear in ``mjData.contact`` (for the collision cost) without producing force before touching.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import mujoco
import numpy as np

from ringcap.body import BodyModelData, rest_joints, rest_vertices
from ringcap.joints import SMPL24, SMPL24_PARENTS
from ringcap.physics.settings import HumanoidSettings

GRAVITY_M_S2 = 9.81
ACTUATED = tuple(range(1, 22))  # SMPL joints with a hinge triplet; 22, 23 (hands) are welded to the wrists
ARM_JOINTS = frozenset({13, 14, 16, 17, 18, 19, 20, 21})
# Intrinsic Euler order (MuJoCo composes a body's joints left to right): the bone axis in the middle.
EULER_ORDER = {j: ("ZXY" if j in ARM_JOINTS else "XYZ") for j in ACTUATED}
_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}
JOINT_RANGE_DEG = 170.0  # hinge limits; wide: the reference decides the pose, limits only catch blow-ups
FOOT_JOINTS = frozenset({7, 8, 10, 11})  # ankles (foot body) and feet (toes): box geoms
RESIDUALS = ("fx", "fy", "fz", "tx", "ty", "tz")
FLOOR_NAME = "floor"


def _group_gain(j: int, s: HumanoidSettings) -> float:
    name = SMPL24[j]
    if "foot" in name:  # toes: a light segment, a stiff servo on it would ring at the simulation step
        return s.kp_wrists_nm_rad
    if "ankle" in name:
        return s.kp_ankles_nm_rad
    if "wrist" in name:
        return s.kp_wrists_nm_rad
    if j in ARM_JOINTS:
        return s.kp_arms_nm_rad
    if name in ("neck", "head"):
        return s.kp_neck_nm_rad
    if "spine" in name:
        return s.kp_spine_nm_rad
    return s.kp_legs_nm_rad


MIN_CAPSULE_LENGTH_M = 0.01  # shortest capsule axis the generator makes, m


@dataclass(frozen=True)
class PersonBody:
    """One person's shape as the generator sees it, canonical frame (Y up, facing +Z), metres.

    Attributes:
        betas: (S,) shape coefficients.
        rest_joints: (24, 3) m rest (T-pose) joints.
        capsules: (24, 2, 3) m capsule end points per SMPL joint body, relative to that joint; for the feet
            (``FOOT_JOINTS``) the min and max corners of an axis-aligned box.
        radii: (24,) m capsule radii (0 for the foot boxes).
    """

    betas: np.ndarray
    rest_joints: np.ndarray
    capsules: np.ndarray
    radii: np.ndarray

    def mass_kg(self, density_kg_m3: float = 1000.0) -> float:
        """Total capsule volume (m^3) x density -> kg (overlaps at the joints counted twice, as MuJoCo does)."""
        length = np.linalg.norm(self.capsules[:, 1] - self.capsules[:, 0], axis=1)
        volume = np.pi * self.radii ** 2 * length + 4.0 / 3.0 * np.pi * self.radii ** 3
        feet = sorted(FOOT_JOINTS)
        volume[feet] = np.prod(self.capsules[feet, 1] - self.capsules[feet, 0], axis=1)
        return float(volume.sum() * density_kg_m3)

    def segments(self) -> tuple[np.ndarray, np.ndarray]:
        """Capsule approximation of every geom for distance metrics: (24, 2, 3) m end points relative to the
        joints and (24,) m radii; a foot box becomes the capsule along its longest side (radius: half its
        smallest side)."""
        ends, radii = self.capsules.copy(), self.radii.copy()
        for j in FOOT_JOINTS:
            lo, hi = self.capsules[j]
            size = hi - lo
            long_axis = int(np.argmax(size))
            r = 0.5 * float(np.min(size))
            centre = 0.5 * (lo + hi)
            half = np.zeros(3)
            half[long_axis] = max(0.0, 0.5 * size[long_axis] - r)
            ends[j] = centre - half, centre + half
            radii[j] = r
        return ends, radii


def person_body(data: BodyModelData, betas: np.ndarray, settings: HumanoidSettings = HumanoidSettings()
                ) -> PersonBody:
    """Fit a capsule per SMPL joint to the rest mesh of shape ``betas`` (S,) -> :class:`PersonBody`.

    Each vertex belongs to the joint with its largest skinning weight; the capsule axis is the principal axis of
    that vertex set, through the middle of its 2nd-98th percentile extent across the axis, its radius the
    ``radius_percentile`` of the vertices' distances from the axis, its ends the 2nd/98th percentiles of their
    projections inset by the radius.
    """
    betas = np.asarray(betas, dtype=np.float64).reshape(-1)
    verts = rest_vertices(data, betas)
    joints = rest_joints(data, betas)
    owner = np.asarray(data.weights).argmax(axis=1)
    capsules = np.zeros((24, 2, 3))
    radii = np.zeros(24)
    for j in range(24):
        pts = verts[owner == j]
        if len(pts) < 4:  # too few vertices for an axis: a small near-sphere at the joint
            radii[j] = 0.03
            capsules[j] = [[0.0, -0.5 * MIN_CAPSULE_LENGTH_M, 0.0], [0.0, 0.5 * MIN_CAPSULE_LENGTH_M, 0.0]]
            continue
        if j in FOOT_JOINTS:
            # feet are boxes (flat soles stand; a capsule's round bottom would sit below the sole): stored as the
            # box's min / max corners relative to the joint, radius 0
            capsules[j] = np.percentile(pts, [1.0, 99.0], axis=0) - joints[j]
            continue
        centre = pts.mean(axis=0)
        _, _, vt = np.linalg.svd(pts - centre, full_matrices=False)
        axis = vt[0]
        # the axis through the middle of the vertices' extent across it, not their centroid: a joint's vertices are
        # surface points and cover one side more densely (spine2 owns most of the chest's front), which moved its
        # capsule 4 cm out of the chest and had two boxers' chests overlap in every clinch
        across = (pts - centre) @ vt[1:].T  # (n, 2)
        centre = centre + (0.5 * (np.percentile(across, 2.0, axis=0) + np.percentile(across, 98.0, axis=0))) @ vt[1:]
        along = (pts - centre) @ axis
        radial = np.linalg.norm(pts - centre - along[:, None] * axis, axis=1)
        r = float(np.percentile(radial, settings.radius_percentile))
        lo, hi = np.percentile(along, [2.0, 98.0])
        lo, hi = lo + r, hi - r
        if hi - lo < MIN_CAPSULE_LENGTH_M:  # a round segment: MuJoCo needs distinct end points
            mid = 0.5 * (lo + hi)
            lo, hi = mid - 0.5 * MIN_CAPSULE_LENGTH_M, mid + 0.5 * MIN_CAPSULE_LENGTH_M
        capsules[j] = centre + np.outer([lo, hi], axis) - joints[j]
        radii[j] = r
    return PersonBody(betas, joints, capsules, radii)


@dataclass(frozen=True)
class PersonIndex:
    """Where person k lives in a compiled model (all int arrays of model addresses).

    Attributes:
        qpos: (70,) qpos addresses (root 7, then hinges by SMPL joint 1..21 in Euler order).
        dof: (69,) qvel addresses, same order (root 6, hinges 63).
        ctrl: (69,) actuator ids: 63 hinge servos (same order), then 6 root residuals.
        body: (24,) body ids per SMPL joint.
        site: (24,) site ids at the SMPL joints.
        geom: (24,) geom ids per SMPL joint body.
        mass_kg: total mass.
        mocap: whether the person is kinematic geometry (mocap bodies) in this model.
    """

    qpos: np.ndarray
    dof: np.ndarray
    ctrl: np.ndarray
    body: np.ndarray
    site: np.ndarray
    geom: np.ndarray
    mass_kg: float
    mocap: bool


@dataclass
class HumanoidModel:
    """A compiled multi-humanoid model: the spec (for MJCF), the model and per-person indices."""

    spec: mujoco.MjSpec
    model: mujoco.MjModel
    persons: tuple[PersonBody, ...]
    index: tuple[PersonIndex, ...]
    settings: HumanoidSettings

    def to_xml(self) -> str:
        """The MJCF of this model (``MjSpec.to_xml``)."""
        return self.spec.to_xml()


def _prefix(k: int) -> str:
    return f"p{k}_"


def _add_person(spec: mujoco.MjSpec, k: int, person: PersonBody, n_persons: int, s: HumanoidSettings,
                eps_m: float, mocap: bool) -> None:
    """Add person k's bodies (tree with joints and actuators, or world-level mocap bodies) to ``spec``."""
    pre = _prefix(k)
    own_bit = 1 << (k + 1)
    others = sum(1 << (i + 1) for i in range(n_persons) if i != k)
    bodies: dict[int, mujoco.MjsBody] = {}
    for j in range(24):
        parent = SMPL24_PARENTS[j]
        if mocap:
            body = spec.worldbody.add_body(name=pre + SMPL24[j], pos=person.rest_joints[j], mocap=True)
        elif parent < 0:
            body = spec.worldbody.add_body(name=pre + SMPL24[j], pos=person.rest_joints[j])
            body.add_freejoint(name=pre + "root")
        else:
            body = bodies[parent].add_body(name=pre + SMPL24[j], pos=person.rest_joints[j] - person.rest_joints[parent])
            if j in EULER_ORDER:
                for axis in EULER_ORDER[j]:
                    body.add_joint(type=mujoco.mjtJoint.mjJNT_HINGE, name=f"{pre}{SMPL24[j]}_{axis.lower()}",
                                   axis=_AXES[axis], range=np.radians([-JOINT_RANGE_DEG, JOINT_RANGE_DEG]),
                                   limited=mujoco.mjtLimited.mjLIMITED_TRUE, armature=s.armature_kg_m2,
                                   damping=s.joint_damping_nm_s)
        bodies[j] = body
        body.add_site(name=f"{pre}{SMPL24[j]}_site", size=[0.01, 0, 0])
        common = dict(name=f"{pre}{SMPL24[j]}_geom", density=s.density_kg_m3, contype=own_bit,
                      conaffinity=1 | others, margin=eps_m, gap=eps_m, friction=[s.friction, 0.005, 0.0001],
                      solref=[s.contact_timeconst_s, 1.0],
                      solimp=[min(0.9, s.contact_dmax), s.contact_dmax, 0.001, 0.5, 2.0])
        if j in FOOT_JOINTS:
            lo, hi = person.capsules[j]
            geom = body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, pos=0.5 * (lo + hi), size=0.5 * (hi - lo), **common)
        else:
            geom = body.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=person.capsules[j].reshape(-1),
                                 size=[person.radii[j], 0, 0], **common)
        if mocap:
            geom.density = 0.0
    if mocap:
        return
    mass = person.mass_kg(s.density_kg_m3)
    for j, axes in EULER_ORDER.items():
        kp = _group_gain(j, s)
        for axis in axes:
            name = f"{pre}{SMPL24[j]}_{axis.lower()}"
            act = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
            act.set_to_position(kp=kp, dampratio=s.damping_ratio)
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
            act.ctrlrange = np.radians([-JOINT_RANGE_DEG, JOINT_RANGE_DEG])
    bound = (s.residual_force_max_frac * mass * GRAVITY_M_S2,) * 3 + (s.residual_torque_max_nm,) * 3
    for i, (name, gear) in enumerate(zip(RESIDUALS, bound)):
        act = spec.add_actuator(name=f"{pre}residual_{name}", target=pre + "root", trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_motor()
        g = np.zeros(6)
        g[i] = gear
        act.gear = g
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.ctrlrange = [-1.0, 1.0]


def build_humanoids(persons: Sequence[PersonBody], settings: HumanoidSettings = HumanoidSettings(),
                    mocap: Sequence[bool] | None = None, collision_margin_m: float = 0.01) -> HumanoidModel:
    """K persons -> a compiled :class:`HumanoidModel` with a floor at z = 0 (world Z up, gravity -Z).

    ``mocap[k]`` True makes person k kinematic geometry (world-level mocap bodies with the same capsules and
    contact bits, no joints or actuators): the block models of the tracker hold the other persons that way.
    """
    settings.validate()
    mocap = tuple(mocap) if mocap is not None else (False,) * len(persons)
    spec = mujoco.MjSpec()
    spec.modelname = f"ringcap_{len(persons)}_humanoids"
    spec.compiler.degree = False  # every angle here is in radians
    spec.option.timestep = settings.timestep_s
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.gravity = [0.0, 0.0, -GRAVITY_M_S2]
    all_bits = sum(1 << (k + 1) for k in range(len(persons)))
    spec.worldbody.add_geom(name=FLOOR_NAME, type=mujoco.mjtGeom.mjGEOM_PLANE, size=[20.0, 20.0, 0.1],
                            contype=1, conaffinity=all_bits, friction=[settings.friction, 0.005, 0.0001],
                            solref=[settings.contact_timeconst_s, 1.0],
                            solimp=[min(0.9, settings.contact_dmax), settings.contact_dmax, 0.001, 0.5, 2.0])
    for k, person in enumerate(persons):
        _add_person(spec, k, person, len(persons), settings, collision_margin_m, mocap[k])
    model = spec.compile()
    index = tuple(_person_index(model, k, p, mocap[k], settings) for k, p in enumerate(persons))
    return HumanoidModel(spec, model, tuple(persons), index, settings)


def _person_index(model: mujoco.MjModel, k: int, person: PersonBody, mocap: bool, s: HumanoidSettings
                  ) -> PersonIndex:
    pre = _prefix(k)
    oid = lambda kind, name: mujoco.mj_name2id(model, kind, name)  # noqa: E731
    body = np.array([oid(mujoco.mjtObj.mjOBJ_BODY, pre + n) for n in SMPL24])
    site = np.array([oid(mujoco.mjtObj.mjOBJ_SITE, f"{pre}{n}_site") for n in SMPL24])
    geom = np.array([oid(mujoco.mjtObj.mjOBJ_GEOM, f"{pre}{n}_geom") for n in SMPL24])
    mass = float(model.body_mass[body].sum()) if not mocap else person.mass_kg(s.density_kg_m3)
    if mocap:
        empty = np.zeros(0, dtype=np.int64)
        return PersonIndex(empty, empty, empty, body, site, geom, mass, True)
    hinges = [f"{pre}{SMPL24[j]}_{a.lower()}" for j, axes in EULER_ORDER.items() for a in axes]
    root = oid(mujoco.mjtObj.mjOBJ_JOINT, pre + "root")
    jids = [oid(mujoco.mjtObj.mjOBJ_JOINT, n) for n in hinges]
    qpos = np.concatenate([model.jnt_qposadr[root] + np.arange(7), model.jnt_qposadr[jids]])
    dof = np.concatenate([model.jnt_dofadr[root] + np.arange(6), model.jnt_dofadr[jids]])
    ctrl = np.array([oid(mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in hinges]
                    + [oid(mujoco.mjtObj.mjOBJ_ACTUATOR, f"{pre}residual_{r}") for r in RESIDUALS])
    return PersonIndex(qpos, dof, ctrl, body, site, geom, mass, False)
