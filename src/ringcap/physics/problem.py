"""One person's tracking problem for iLQR: its humanoid simulated in a *block model* where the other persons are
kinematic geometry (mocap bodies following their current plans), with the poster's cost

    L_t = w1 ||u_t - u_ref,t||^2 + w2 (||p_t - p_ref,t||^2 + root position / orientation) + w3 ||v_t - v_ref,t||^2
          + w4 sum_{i in me, j in others} max(0, eps - dist(G_i, G_j))^2
          + w_floor sum_{i in me} max(0, -dist(G_i, floor))^2

``u`` are the servo target angles and the root residuals. L_reg is ``||u - u_ref||^2`` (not the poster's
``||u||^2``: with position servos u is an angle, and zero is a pose, not "no effort"), with
``u_ref = q_ref + (kv + damping) / kp * qdot_ref`` (:func:`ringcap.physics.mpc.velocity_feedforward`): the control
that makes each servo a PD tracker of the reference angle *and* rate; the residuals are weighted separately, per
unit of their bound. Targets are clamped to ``u_ref +- control_deviation_max_rad``. We do not add the
``||u_t - u_{t-1}||^2`` term: u_ref is already smooth, and the pull toward it keeps the controls from jumping.
``p`` are the 23 non-root joints relative to the root joint, in world axes when ``world_offsets`` (then a trunk
that leans or turns away from the reference costs at every joint, as it does in the MPJPE) else in the root frame.
Transition Jacobians come from ``mujoco.mjd_transitionFD`` every ``derivative_skip`` knots (linearly interpolated
between; a knot whose finite difference straddles a contact switch, with entries orders of magnitude above the
others', is replaced by its nearest sound neighbour: :func:`replace_outlier_knots`); the cost's Gauss-Newton
expansion is analytic (site and contact-point Jacobians).
Optimising one person at a time against the others' plans makes each derivative about 4x cheaper than on the joint
model (cost grows with nv^2).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ringcap.physics.humanoid import FLOOR_NAME, HumanoidModel, PersonIndex
from ringcap.physics.ilqr import CostExpansion, Policy, Trajectory
from ringcap.physics.settings import TrackingSettings

FD_EPS = 1e-6
# A knot's largest |A| entry this many times the median knot's is a finite difference across a contact switch
# (measured on demo02: 1.6e6 against a median of 5e2; the backward pass then failed at any regularisation).
DERIVATIVE_OUTLIER_RATIO = 100.0


def replace_outlier_knots(A: np.ndarray, B: np.ndarray, ratio: float = DERIVATIVE_OUTLIER_RATIO) -> int:
    """Replace, in place, knots of (n, nx, nx) A and (n, nx, nu) B whose largest |A| entry exceeds ``ratio`` times
    the median knot's by the nearest other knot's (ties: the earlier); returns how many were replaced. All knots
    outliers (impossible by the median) or fewer than 3 knots: nothing changes."""
    n = A.shape[0]
    if n < 3:
        return 0
    scale = np.abs(A).reshape(n, -1).max(axis=1)
    bad = ~(scale <= ratio * np.nanmedian(scale))  # NaN counts as an outlier
    good = np.flatnonzero(~bad)
    if not bad.any() or len(good) == 0:
        return 0
    for t in np.flatnonzero(bad):
        src = good[np.argmin(np.abs(good - t))]
        A[t], B[t] = A[src], B[src]
    return int(bad.sum())


@dataclass(frozen=True)
class Reference:
    """Reference motion of K persons at simulation steps (N steps, padded past the last frame).

    Attributes (per person k, step s): qpos (K, N, 70), qvel (K, N, 69), ctrl (K, N, 69) servo targets (rad) and
    zero residuals, joints (K, N, 24, 3) m world, prel (K, N, 23, 3) m non-root joints in the root frame,
    root_mat (K, N, 3, 3), body_pos (K, N, 24, 3) m and body_quat (K, N, 24, 4) of the 24 bodies.
    """

    qpos: np.ndarray
    qvel: np.ndarray
    ctrl: np.ndarray
    joints: np.ndarray
    prel: np.ndarray
    root_mat: np.ndarray
    body_pos: np.ndarray
    body_quat: np.ndarray


def _vee_skew(m: np.ndarray) -> np.ndarray:
    """(..., 3, 3) -> (..., 3): the axis of the skew part (sin(angle) * axis for a rotation)."""
    return 0.5 * np.stack([m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0], m[..., 1, 0] - m[..., 0, 1]], -1)


# A contact the cost penalises: own geom, point (3,) m, normal towards me (3,), distance m, margin m, weight.
Contact = tuple[int, np.ndarray, np.ndarray, float, float, float]


@dataclass
class Knots:
    """What a rollout recorded per knot for the cost expansion: own body poses (for the others' block models) and
    the contacts the cost penalises (:data:`Contact`)."""

    body_pos: np.ndarray
    body_quat: np.ndarray
    contacts: list[list[Contact]]


class PersonProblem:
    """iLQR problem (see :mod:`ringcap.physics.ilqr`) of person k tracking its reference from step ``start``."""

    def __init__(self, block: HumanoidModel, k: int, reference: Reference, settings: TrackingSettings) -> None:
        self.m = block.model
        self.d = mujoco.MjData(self.m)
        self.d_fd = mujoco.MjData(self.m)
        self.d_jac = mujoco.MjData(self.m)
        self.k = k
        self.idx: PersonIndex = block.index[k]
        self.ref = reference
        self.s = settings
        self.nq, self.nv = self.m.nq, self.m.nv
        self.nx, self.nu = 2 * self.nv, self.m.nu
        # block-model order of the person's own coordinates (identity up to MuJoCo's tree order)
        self.ctrl_lo, self.ctrl_hi = self.m.actuator_ctrlrange[:, 0].copy(), self.m.actuator_ctrlrange[:, 1].copy()
        self.others = [j for j, ix in enumerate(block.index) if ix.mocap]
        self.mocap_ids = {j: self.m.body_mocapid[block.index[j].body] for j in self.others}
        owner = np.full(self.m.ngeom, -1)
        for j, ix in enumerate(block.index):
            owner[ix.geom] = j
        self.geom_owner = owner
        self.own_geom_body = {int(g): int(self.m.geom_bodyid[g]) for g in self.idx.geom}
        self.floor = mujoco.mj_name2id(self.m, mujoco.mjtObj.mjOBJ_GEOM, FLOOR_NAME)
        w = np.zeros(self.nu)
        w[self.idx.ctrl[:-6]] = settings.w_control
        w[self.idx.ctrl[-6:]] = settings.w_residual
        self.w_ctrl = w
        # canonical control of block actuator a is canonical index _ctrl_order[a] (inverse of idx.ctrl)
        self._ctrl_order = np.empty(self.nu, dtype=np.int64)
        self._ctrl_order[self.idx.ctrl] = np.arange(self.nu)
        self.is_servo = np.zeros(self.nu, dtype=bool)
        self.is_servo[self.idx.ctrl[:-6]] = True
        self.start = 0
        self.other_pos: dict[int, np.ndarray] = {}
        self.other_quat: dict[int, np.ndarray] = {}

    # --- window -------------------------------------------------------------------------------------------------
    def set_window(self, start: int, others: dict[int, tuple[np.ndarray, np.ndarray]]) -> None:
        """Plan from simulation step ``start``; ``others[j]`` = (body_pos (H+1, 24, 3), body_quat (H+1, 24, 4)) of
        person j along the horizon."""
        self.start = start
        for j, (pos, quat) in others.items():
            self.other_pos[j], self.other_quat[j] = pos, quat

    def _set_mocap(self, d: mujoco.MjData, t: int) -> None:
        for j in self.others:
            pos, quat = self.other_pos[j], self.other_quat[j]
            i = min(t, len(pos) - 1)
            d.mocap_pos[self.mocap_ids[j]] = pos[i]
            d.mocap_quat[self.mocap_ids[j]] = quat[i]

    def clip(self, u: np.ndarray, step: int) -> np.ndarray:
        """Controls (nu,) clamped to the actuator ranges and the servo targets to within
        ``control_deviation_max_rad`` of the reference angles at ``step`` (a bad feedback step cannot whip a light
        segment into an unstable simulation)."""
        ref = self.ref.ctrl[self.k, step][self._ctrl_order]
        dev = self.s.control_deviation_max_rad
        lo = np.where(self.is_servo, np.maximum(self.ctrl_lo, ref - dev), self.ctrl_lo)
        hi = np.where(self.is_servo, np.minimum(self.ctrl_hi, ref + dev), self.ctrl_hi)
        return np.clip(u, lo, hi)

    # --- conversions --------------------------------------------------------------------------------------------
    def state_from(self, qpos70: np.ndarray, qvel69: np.ndarray) -> np.ndarray:
        """Person's qpos (70,) / qvel (69,) in canonical order -> raw block state (nq + nv,)."""
        x = np.zeros(self.nq + self.nv)
        x[self.idx.qpos] = qpos70
        x[self.nq + self.idx.dof] = qvel69
        return x

    def state_difference(self, x: np.ndarray, x_ref: np.ndarray) -> np.ndarray:
        dq = np.zeros(self.nv)
        mujoco.mj_differentiatePos(self.m, dq, 1.0, x_ref[: self.nq], x[: self.nq])
        return np.concatenate([dq, x[self.nq:] - x_ref[self.nq:]])

    # --- cost ---------------------------------------------------------------------------------------------------
    def _contacts(self, d: mujoco.MjData) -> list[Contact]:
        """Contacts the cost penalises: (own geom, point (3,), normal towards me (3,), dist m, margin m, weight) for
        geoms of other persons closer than ``collision_margin_m`` (L_collision) and floor contacts that penetrate
        (weight ``w_floor``: the planner avoids stamping through the soft floor contact)."""
        out: list[Contact] = []
        if d.ncon == 0:
            return out
        geom = d.contact.geom
        owner = self.geom_owner[geom]
        cross = (owner[:, 0] >= 0) & (owner[:, 1] >= 0) & (owner[:, 0] != owner[:, 1]) & (
            (owner[:, 0] == self.k) | (owner[:, 1] == self.k))
        floor = ((geom[:, 0] == self.floor) & (owner[:, 1] == self.k)) | ((geom[:, 1] == self.floor)
                                                                          & (owner[:, 0] == self.k))
        hits = (cross & (d.contact.dist < self.s.collision_margin_m)) | (floor & (d.contact.dist < 0.0))
        for c in np.nonzero(hits)[0]:
            mine_first = owner[c, 0] == self.k
            normal = d.contact.frame[c, :3] * (-1.0 if mine_first else 1.0)  # from the other geom towards me
            margin, weight = (0.0, self.s.w_floor) if floor[c] else (self.s.collision_margin_m, self.s.w_collision)
            out.append((int(geom[c, 0] if mine_first else geom[c, 1]), d.contact.pos[c].copy(), normal.copy(),
                        float(d.contact.dist[c]), margin, weight))
        return out

    def _pose_cost(self, d: mujoco.MjData, qvel: np.ndarray, step: int, k: int) -> float:
        ref = self.ref
        sites = d.site_xpos[self.idx.site]
        rot = d.xmat[self.idx.body[0]].reshape(3, 3)
        if self.s.world_offsets:
            rel = (sites[1:] - sites[0]) - (ref.joints[k, step, 1:] - ref.joints[k, step, :1])
        else:
            rel = (sites[1:] - sites[0]) @ rot - ref.prel[k, step]
        c = self.s.w_position * float(np.sum(rel ** 2))
        c += self.s.w_root_position * float(np.sum((sites[0] - ref.joints[k, step, 0]) ** 2))
        c += self.s.w_root_orientation * float(np.sum(_vee_skew(rot @ ref.root_mat[k, step].T) ** 2))
        dv = qvel[self.idx.dof] - ref.qvel[k, step]
        return c + self.s.w_velocity * float(dv @ dv)

    def _collision_cost(self, contacts: list) -> float:
        return sum(weight * (margin - dist) ** 2 for _, _, _, dist, margin, weight in contacts)

    def rollout(self, x0: np.ndarray, policy: Policy, horizon: int) -> Trajectory:
        m, d, k = self.m, self.d, self.k
        d.qpos[:], d.qvel[:] = x0[: self.nq], x0[self.nq:]
        X = np.zeros((horizon + 1, self.nq + self.nv))
        U = np.zeros((horizon, self.nu))
        X[0] = x0
        nb = len(self.idx.body)
        knots = Knots(np.zeros((horizon + 1, nb, 3)), np.zeros((horizon + 1, nb, 4)), [])
        cost = 0.0
        for t in range(horizon + 1):
            step = self.start + t
            self._set_mocap(d, t)
            if t < horizon:
                u = self.clip(policy(t, X[t]), step)
                U[t] = u
                d.ctrl[:] = u
                mujoco.mj_step(m, d)  # forward at X[t] (positions, contacts stay those of X[t]), then integrate
                du = u - self.ref.ctrl[k, step][self._ctrl_order]
                cost += float(self.w_ctrl @ (du * du))
                X[t + 1, : self.nq], X[t + 1, self.nq:] = d.qpos, d.qvel
                qvel_t = X[t, self.nq:]
            else:
                mujoco.mj_fwdPosition(m, d)
                qvel_t = X[t, self.nq:]
            contacts = self._contacts(d)
            knots.contacts.append(contacts)
            knots.body_pos[t] = d.xpos[self.idx.body]
            knots.body_quat[t] = d.xquat[self.idx.body]
            cost += self._pose_cost(d, qvel_t, step, k) + self._collision_cost(contacts)
        return Trajectory(X, U, cost, knots)

    def cost_expansion(self, traj: Trajectory) -> CostExpansion:
        m, d, k, s = self.m, self.d_jac, self.k, self.s
        horizon, nv = traj.U.shape[0], self.nv
        lx = np.zeros((horizon + 1, self.nx))
        lxx = np.zeros((horizon + 1, self.nx, self.nx))
        jacp = np.zeros((3, nv))
        jacr = np.zeros((3, nv))
        site_jac = np.zeros((23, 3, nv))
        root_jac = np.zeros((3, nv))
        order = self._ctrl_order
        for t in range(horizon + 1):
            step = self.start + t
            d.qpos[:], d.qvel[:] = traj.X[t, : self.nq], traj.X[t, self.nq:]
            self._set_mocap(d, t)
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            sites = d.site_xpos[self.idx.site]
            root_body = self.idx.body[0]
            rot = d.xmat[root_body].reshape(3, 3)
            for i, sid in enumerate(self.idx.site[1:]):
                mujoco.mj_jacSite(m, d, site_jac[i], None, sid)
            if s.world_offsets:
                # x_i - x_root in the world: the root's rotation moves every joint (a leaning trunk costs)
                mujoco.mj_jacSite(m, d, root_jac, None, self.idx.site[0])
                jp = (site_jac - root_jac[None]).reshape(-1, nv)
                rp = ((sites[1:] - sites[0]) - (self.ref.joints[k, step, 1:] - self.ref.joints[k, step, :1])
                      ).reshape(-1)
            else:
                # p_rel = R^T (x_i - x_root) does not depend on the root's dofs; on the hinges it is R^T dx_i
                jp = np.einsum("ba,ibv->iav", rot, site_jac)
                jp[..., self.idx.dof[:6]] = 0.0
                jp = jp.reshape(-1, nv)
                rp = ((sites[1:] - sites[0]) @ rot - self.ref.prel[k, step]).reshape(-1)
            gq = s.w_position * jp.T @ rp
            hq = s.w_position * jp.T @ jp
            mujoco.mj_jacBody(m, d, jacp, jacr, root_body)
            r_root = sites[0] - self.ref.joints[k, step, 0]
            gq += s.w_root_position * jacp.T @ r_root
            hq += s.w_root_position * jacp.T @ jacp
            r_ori = _vee_skew(rot @ self.ref.root_mat[k, step].T)
            gq += s.w_root_orientation * jacr.T @ r_ori
            hq += s.w_root_orientation * jacr.T @ jacr
            for geom, point, normal, dist, margin, weight in traj.extras.contacts[t]:
                mujoco.mj_jac(m, d, jacp, None, point, self.own_geom_body[geom])
                jc = normal @ jacp  # d dist / dq: moving along the normal (away from the other) opens the gap
                gq += weight * (-(margin - dist)) * jc
                hq += weight * np.outer(jc, jc)
            dv = traj.X[t, self.nq:][self.idx.dof] - self.ref.qvel[k, step]
            lx[t, :nv] = 2.0 * gq
            lxx[t, :nv, :nv] = 2.0 * hq
            lx[t, nv + self.idx.dof] = 2.0 * s.w_velocity * dv
            lxx[t, nv + self.idx.dof, nv + self.idx.dof] = 2.0 * s.w_velocity
        du = traj.U - self.ref.ctrl[k, self.start: self.start + horizon][:, order]
        lu = 2.0 * self.w_ctrl * du
        luu = np.zeros((horizon, self.nu, self.nu))
        luu[:, np.arange(self.nu), np.arange(self.nu)] = 2.0 * self.w_ctrl
        return CostExpansion(lx, lu, lxx, luu, np.zeros((horizon, self.nu, self.nx)))

    def derivatives(self, traj: Trajectory) -> tuple[np.ndarray, np.ndarray]:
        m, d = self.m, self.d_fd
        horizon = traj.U.shape[0]
        A = np.zeros((horizon, self.nx, self.nx))
        B = np.zeros((horizon, self.nx, self.nu))
        knots = sorted(set(range(0, horizon, self.s.derivative_skip)) | {horizon - 1})
        for t in knots:
            d.qpos[:], d.qvel[:] = traj.X[t, : self.nq], traj.X[t, self.nq:]
            d.ctrl[:] = traj.U[t]
            self._set_mocap(d, t)
            mujoco.mjd_transitionFD(m, d, FD_EPS, False, A[t], B[t], None, None)
        knot_a, knot_b = A[knots], B[knots]
        if replace_outlier_knots(knot_a, knot_b):
            A[knots], B[knots] = knot_a, knot_b
        for a, b in zip(knots[:-1], knots[1:]):
            for t in range(a + 1, b):
                w = (t - a) / (b - a)
                A[t] = (1 - w) * A[a] + w * A[b]
                B[t] = (1 - w) * B[a] + w * B[b]
        return A, B
