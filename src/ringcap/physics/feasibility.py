"""Dynamic feasibility of a kinematic motion: the wrench about the centre of mass no floor contact can supply.

A body moved by its own joints changes its momentum and its angular momentum about its centre of mass (COM) only
through the floor's forces at its feet::

    m (a_com - g) = sum_i f_i,        dL/dt = sum_i (p_i - c) x f_i,        f_i in the friction cone at p_i.

A kinematic motion (a fit, a synthetic truth) need not obey this. What is left over after the best contact forces
is the least root residual any tracker needs to follow it exactly, so it bounds the physics stage's residual from
below, whatever the controller. Its moment, divided by the body's weight, is how far outside the feet the centre of
pressure would have to lie.

The contact forces are found by non-negative least squares over the edges of a friction pyramid at each contact
point, with the force rows weighted :data:`FORCE_WEIGHT` times the moment rows: the floor supplies all the force it
can first, and the moment is what remains. Derivatives are central differences at the motion's frame rate; noise
in the motion raises the figures; a fixed low-pass in seconds (:data:`SMOOTHING_S`) comes first.
"""

from __future__ import annotations

import mujoco
import numpy as np
from scipy.optimize import nnls
from scipy.spatial import ConvexHull, QhullError

from ringcap.physics.floor import smooth_qpos
from ringcap.physics.humanoid import HumanoidModel
from ringcap.physics.reference import qvel_from_qpos

GRAVITY = np.array([0.0, 0.0, -9.81])  # m/s^2, floor frame (z up)
FOOT_BODIES = (7, 8, 10, 11)  # SMPL joints whose box geoms touch the floor: ankles (heels) and feet (toes)
CONTACT_TOLERANCE_M = 0.03  # a foot-box corner within this of the floor (or below it) bears load
FORCE_WEIGHT = 100.0  # N rows against N m rows of the least squares: forces are matched before moments
# Gaussian sigma of the low-pass before the derivatives, s: second differences amplify a fit's frame-to-frame noise
# by fps^2, so without it one motion reads ~2x worse at 60 fps than at 30 (the Pose2Sim man's fit: 105 -> 56 N m
# by subsampling alone); with it the figure is the motion's and not its frame rate's
SMOOTHING_S = 1.0 / 30.0


def _pyramid(mu: float) -> np.ndarray:
    """(4, 3) edges of the linearised friction cone (unit normal force, tangential mu along +-x, +-y)."""
    return np.array([[mu, 0.0, 1.0], [-mu, 0.0, 1.0], [0.0, mu, 1.0], [0.0, -mu, 1.0]])


def box_corners(centre: np.ndarray, rotation: np.ndarray, half_size: np.ndarray) -> np.ndarray:
    """(3,) m centre, (3, 3) rotation (columns: the box's axes in the world) and (3,) m half sides -> (8, 3) m."""
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=np.float64)
    return centre + (signs * half_size) @ rotation.T


def contact_points(corners: np.ndarray, floor_z_m: float = 0.0, tolerance_m: float = CONTACT_TOLERANCE_M
                   ) -> np.ndarray:
    """The foot-box corners (N, 3) m that bear load (within ``tolerance_m`` of the floor, or below it) -> (M, 3) m,
    moved onto the floor."""
    corners = np.asarray(corners, dtype=np.float64).reshape(-1, 3)
    down = corners[corners[:, 2] < floor_z_m + tolerance_m].copy()
    down[:, 2] = floor_z_m
    return down


def unsupported_wrench(wrench: np.ndarray, com: np.ndarray, contacts: np.ndarray, mu: float = 1.0) -> np.ndarray:
    """The part of a body's required wrench no contact can supply: (6,) [force N, moment about the COM N m] the
    floor must apply (``m (a - g)``, ``dL/dt``), (3,) m COM, (N, 3) m contact points, friction coefficient -> (6,)
    residual [force N, moment N m] (the whole wrench where N = 0)."""
    wrench = np.asarray(wrench, dtype=np.float64)
    if len(contacts) == 0:
        return wrench.copy()
    edges = _pyramid(mu)  # (4, 3)
    moments = np.cross((np.asarray(contacts) - com)[:, None, :], edges[None])  # (N, 4, 3) about the COM per newton
    # (6, 4N): each pyramid edge's wrench per newton along it
    basis = np.concatenate([np.broadcast_to(edges, moments.shape), moments], axis=-1).reshape(-1, 6).T
    scale = np.array([FORCE_WEIGHT] * 3 + [1.0] * 3)
    magnitudes, _ = nnls(basis * scale[:, None], wrench * scale)
    return wrench - basis @ magnitudes


def centre_of_pressure(wrench: np.ndarray, com: np.ndarray) -> np.ndarray:
    """Where on the floor (z = 0) the floor's whole force must act to give a body its wrench: (T, 6) [force N,
    moment about the COM N m] and (T, 3) m COM -> (T, 2) m (NaN where the vertical force is not positive)."""
    force, moment = wrench[:, :3], wrench[:, 3:]
    fz = np.where(force[:, 2] > 0.0, force[:, 2], np.nan)
    rz = -com[:, 2]
    rx = (rz * force[:, 0] - moment[:, 1]) / fz
    ry = (moment[:, 0] + rz * force[:, 1]) / fz
    return com[:, :2] + np.stack([rx, ry], axis=-1)


def nearest_in_hull(point: np.ndarray, support: np.ndarray) -> np.ndarray:
    """The point of the convex hull of ``support`` (N, 2) m nearest to ``point`` (2,) m (itself when inside)."""
    try:
        hull = support[ConvexHull(support).vertices]  # counter-clockwise
    except (QhullError, ValueError):  # fewer than three points, or all on one line: the segment they span
        axis = support[np.argmax(np.linalg.norm(support - support[0], axis=1))] - support[0]
        hull = support[[np.argmin(support @ axis), np.argmax(support @ axis)]] if axis @ axis > 0 else support[:1]
    edges = list(zip(hull, np.roll(hull, -1, axis=0)))
    if len(hull) >= 3 and all((b[0] - a[0]) * (point[1] - a[1]) - (b[1] - a[1]) * (point[0] - a[0]) >= 0.0
                              for a, b in edges):
        return point.copy()
    best, best_d = hull[0], np.inf
    for a, b in edges:
        ab = b - a
        u = float(np.clip(((point - a) @ ab) / (ab @ ab), 0.0, 1.0)) if ab @ ab > 0 else 0.0
        q = a + u * ab
        if (d := float(np.linalg.norm(point - q))) < best_d:
            best, best_d = q, d
    return best


def body_weight_n(model: HumanoidModel, k: int) -> float:
    """Person k's weight, N (his tree's mass times g)."""
    return float(model.model.body_subtreemass[model.index[k].body[0]]) * -GRAVITY[2]


def motion_wrench(model: HumanoidModel, k: int, qpos: np.ndarray, fps: float
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The wrench the floor would have to apply to move person k of ``model`` along ``qpos`` (T, 70) (canonical
    coordinates, floor frame, frames at ``fps`` Hz) -> (T, 6) [m (a_com - g) N, dL/dt about the COM N m], the
    (T, 3) m COM and the (T, 4, 8, 3) m corners of the foot boxes (heels and toes). COM and angular momentum of the
    person's tree come from MuJoCo (``mj_subtreeVel``)."""
    m = model.model
    d = mujoco.MjData(m)
    ix = model.index[k]
    root = ix.body[0]
    qpos = np.asarray(qpos, dtype=np.float64)
    qvel = qvel_from_qpos(qpos, 1.0 / fps)
    com = np.zeros((len(qpos), 3))
    momentum = np.zeros((len(qpos), 3))
    feet = [int(ix.geom[j]) for j in FOOT_BODIES]
    corners = np.zeros((len(qpos), len(feet), 8, 3))
    for t in range(len(qpos)):
        d.qpos[ix.qpos] = qpos[t]
        d.qvel[ix.dof] = qvel[t]
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_comVel(m, d)
        mujoco.mj_subtreeVel(m, d)
        com[t] = d.subtree_com[root]
        momentum[t] = d.subtree_angmom[root]
        for i, g in enumerate(feet):
            corners[t, i] = box_corners(d.geom_xpos[g], d.geom_xmat[g].reshape(3, 3), m.geom_size[g])
    mass = float(m.body_subtreemass[root])
    accel, torque = np.zeros_like(com), np.zeros_like(momentum)
    if len(qpos) >= 3:
        accel = np.asarray(np.gradient(np.gradient(com, 1.0 / fps, axis=0), 1.0 / fps, axis=0))
        torque = np.asarray(np.gradient(momentum, 1.0 / fps, axis=0))
    return np.concatenate([mass * (accel - GRAVITY), torque], axis=1), com, corners


def smoothed_wrench(model: HumanoidModel, k: int, qpos: np.ndarray, fps: float, smoothing_s: float = SMOOTHING_S
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`motion_wrench` of ``qpos`` (T, 70) low-passed over ``smoothing_s`` first (:data:`SMOOTHING_S`)."""
    return motion_wrench(model, k, smooth_qpos(np.asarray(qpos, np.float64), smoothing_s * fps), fps)


def unsupported_series(model: HumanoidModel, k: int, qpos: np.ndarray, fps: float, floor_z_m: float = 0.0,
                       mu: float | None = None, smoothing_s: float = SMOOTHING_S) -> np.ndarray:
    """Per frame of person k's motion ``qpos`` (T, 70) (floor frame, ``fps`` Hz), low-passed over ``smoothing_s``:
    the unsupported force as a percentage of body weight and the unsupported moment about the COM in N m ->
    (T, 2). ``mu``: the friction coefficient (None: the humanoids' own)."""
    wrench, com, corners = smoothed_wrench(model, k, qpos, fps, smoothing_s)
    friction = float(model.settings.friction) if mu is None else float(mu)
    weight = body_weight_n(model, k)
    out = np.zeros((len(qpos), 2))
    for t in range(len(qpos)):
        left = unsupported_wrench(wrench[t], com[t], contact_points(corners[t], floor_z_m), friction)
        out[t] = np.linalg.norm(left[:3]) / weight * 100.0, np.linalg.norm(left[3:])
    return out


def cop_overhang_mm(model: HumanoidModel, qpos: np.ndarray, fps: float) -> np.ndarray:
    """Each person's motion (K, T, 70) (floor frame) -> (K, T) mm: his unsupported moment over his weight, how far
    outside his feet the centre of pressure would have to lie."""
    out = np.stack([unsupported_series(model, k, qpos[k], fps)[:, 1] / body_weight_n(model, k) * 1000.0
                    for k in range(len(qpos))])
    return np.round(out, 3)  # below a micrometre is the least squares' rounding (it printed as 2e-13 mm)
