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
Transition Jacobians come from ``mujoco.mjd_transitionFD`` (A; B in closed form, :mod:`ringcap.physics.jacobians`,
with ``analytic_control_jacobian``) every ``derivative_skip`` knots (linearly interpolated between; a knot whose
finite difference straddles a contact switch, with entries orders of magnitude above the others', is replaced by its
nearest sound neighbour: :func:`replace_outlier_knots`); the cost's Gauss-Newton
expansion is analytic (site and contact-point Jacobians). With ``derivative_reuse`` the knots lie on the simulation
steps that are multiples of ``derivative_skip`` (plus, with ``derivative_window_ends``, each window's first and last;
without, the nearest knot's Jacobians hold there), so that the next iterations and re-plans meet them again: a
knot's Jacobians are kept (:class:`Linearization`) and reused while its positions moved at most
``derivative_reuse_tolerance`` and the same contacts make force there.
Optimising one person at a time against the others' plans makes each derivative about 4x cheaper than on the joint
model (cost grows with nv^2).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ringcap.physics.humanoid import FLOOR_NAME, HumanoidModel, PersonIndex
from ringcap.physics.ilqr import CostExpansion, Policy, Trajectory
from ringcap.physics.jacobians import control_jacobian, rotation_dofs, unsupported_reason
from ringcap.physics.settings import TrackingSettings

FD_EPS = 1e-6
# A knot's largest |A| entry this many times the median knot's is a finite difference across a contact switch
# (measured on demo02: 1.6e6 against a median of 5e2; the backward pass then failed at any regularisation).
DERIVATIVE_OUTLIER_RATIO = 100.0
_CROSS_PAIR, _FLOOR_PAIR = 1, 2  # kinds of geom pair in PersonProblem._pair_kind (0: not in the cost)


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


@dataclass
class Linearization:
    """Transition Jacobians taken at one knot: the raw state there, its active contacts (:func:`active_contacts`)
    and A (nx, nx), B (nx, nu)."""

    x: np.ndarray
    contacts: bytes
    A: np.ndarray
    B: np.ndarray


def active_contacts(d: mujoco.MjData) -> bytes:
    """The geom pairs of the contacts that make constraint force (not in their gap), sorted, as bytes: a knot whose
    set differs has different transition Jacobians however close its state."""
    if d.ncon == 0:
        return b""
    pairs = np.sort(d.contact.geom[d.contact.exclude == 0], axis=1)
    return np.unique(pairs, axis=0).tobytes() if len(pairs) else b""


def interpolate_knots(A: np.ndarray, B: np.ndarray, knots: list[int]) -> None:
    """Fill, in place, the knots of A (H, nx, nx) and B (H, nx, nu) between the sorted ``knots`` linearly."""
    for a, b in zip(knots[:-1], knots[1:]):
        if b - a < 2:
            continue
        w = (np.arange(a + 1, b) - a)[:, None, None] / (b - a)
        A[a + 1: b] = (1.0 - w) * A[a] + w * A[b]
        B[a + 1: b] = (1.0 - w) * B[a] + w * B[b]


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
        self._mine = owner == k
        self._other = (owner >= 0) & (owner != k)
        self.own_geom_body = {int(g): int(self.m.geom_bodyid[g]) for g in self.idx.geom}
        self.floor = mujoco.mj_name2id(self.m, mujoco.mjtObj.mjOBJ_GEOM, FLOOR_NAME)
        # what a contact between geoms (a, b) is to the cost, either order: mine with another's (penalised closer
        # than the margin), mine with the floor (penalised below it), or nothing
        mine, other = self._mine, self._other
        kind = np.zeros((self.m.ngeom, self.m.ngeom), dtype=np.int8)
        kind[np.ix_(mine, other)] = kind[np.ix_(other, mine)] = _CROSS_PAIR
        kind[self.floor, mine] = kind[mine, self.floor] = _FLOOR_PAIR
        self._pair_kind = kind
        self._kind_threshold = np.array([-np.inf, settings.collision_margin_m, 0.0])  # by kind: dist below it counts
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
        # the others' mocap poses along the window, (L, nmocap, 3) / (L, nmocap, 4), index min(t, L - 1)
        self._mocap_pos = self.d.mocap_pos[None].copy()
        self._mocap_quat = self.d.mocap_quat[None].copy()
        self._bounds: tuple[int, int, np.ndarray, np.ndarray, np.ndarray] | None = None
        self.linearizations: dict[int, Linearization] = {}  # by simulation step, for derivative_reuse
        # B in closed form where the model allows (physics/jacobians.py); None: both Jacobians by finite differences
        self.analytic_b = settings.analytic_control_jacobian and unsupported_reason(self.m) is None
        self._rotations = rotation_dofs(self.m)  # the quaternions' dofs (jacobians.control_jacobian, position_step)
        self.fd_computed = 0  # transition derivatives taken / reused (derivative_reuse), for the benchmark
        self.fd_reused = 0

    @property
    def position_step(self) -> tuple[float, np.ndarray] | None:
        """(h, rows) of q' = q + h v' (MuJoCo's Euler-type integrators; None for RK4), rows the tangent positions
        where it does not hold (free and ball joints' rotations): see ``ilqr.StepStructure``."""
        if self.m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4:
            return None
        rows = np.concatenate(self._rotations) if self._rotations else np.zeros(0, dtype=np.int64)
        return float(self.m.opt.timestep), rows

    # --- window -------------------------------------------------------------------------------------------------
    def set_window(self, start: int, others: dict[int, tuple[np.ndarray, np.ndarray]]) -> None:
        """Plan from simulation step ``start``; ``others[j]`` = (body_pos (H+1, 24, 3), body_quat (H+1, 24, 4)) of
        person j along the horizon."""
        self.start = start
        for j, (pos, quat) in others.items():
            self.other_pos[j], self.other_quat[j] = pos, quat
        if self.others and all(j in self.other_pos for j in self.others):
            n = max(len(self.other_pos[j]) for j in self.others)
            mpos = np.repeat(self.d.mocap_pos[None], n, axis=0)
            mquat = np.repeat(self.d.mocap_quat[None], n, axis=0)
            for j in self.others:
                i = np.minimum(np.arange(n), len(self.other_pos[j]) - 1)
                mpos[:, self.mocap_ids[j]] = self.other_pos[j][i]
                mquat[:, self.mocap_ids[j]] = self.other_quat[j][i]
            self._mocap_pos, self._mocap_quat = mpos, mquat
        self._bounds = None
        for step in [s for s in self.linearizations if s < start]:  # knots behind the window are not needed again
            del self.linearizations[step]

    def _set_mocap(self, d: mujoco.MjData, t: int) -> None:
        if self.others:
            i = min(t, len(self._mocap_pos) - 1)
            d.mocap_pos[:] = self._mocap_pos[i]
            d.mocap_quat[:] = self._mocap_quat[i]

    def clip(self, u: np.ndarray, step: int) -> np.ndarray:
        """Controls (nu,) clamped to the actuator ranges and the servo targets to within
        ``control_deviation_max_rad`` of the reference angles at ``step`` (a bad feedback step cannot whip a light
        segment into an unstable simulation)."""
        lo, hi = self._clip_bounds(self.ref.ctrl[self.k, step][self._ctrl_order])
        return np.clip(u, lo, hi)

    def _clip_bounds(self, ref_u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(..., nu) reference controls -> the bounds ``clip`` applies, same shape."""
        dev = self.s.control_deviation_max_rad
        lo = np.where(self.is_servo, np.maximum(self.ctrl_lo, ref_u - dev), self.ctrl_lo)
        hi = np.where(self.is_servo, np.minimum(self.ctrl_hi, ref_u + dev), self.ctrl_hi)
        return lo, hi

    def _window_bounds(self, horizon: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Reference controls (H, nu) of the window and their clip bounds lo, hi (H, nu), cached per window."""
        if self._bounds is None or self._bounds[:2] != (self.start, horizon):
            ref_u = self.ref.ctrl[self.k, self.start: self.start + horizon][:, self._ctrl_order]
            self._bounds = (self.start, horizon, ref_u, *self._clip_bounds(ref_u))
        return self._bounds[2:]

    # --- conversions --------------------------------------------------------------------------------------------
    def state_from(self, qpos70: np.ndarray, qvel69: np.ndarray) -> np.ndarray:
        """Person's qpos (70,) / qvel (69,) in canonical order -> raw block state (nq + nv,)."""
        x = np.zeros(self.nq + self.nv)
        x[self.idx.qpos] = qpos70
        x[self.nq + self.idx.dof] = qvel69
        return x

    def state_difference(self, x: np.ndarray, x_ref: np.ndarray) -> np.ndarray:
        dx = np.empty(self.nx)
        mujoco.mj_differentiatePos(self.m, dx[: self.nv], 1.0, x_ref[: self.nq], x[: self.nq])
        np.subtract(x[self.nq:], x_ref[self.nq:], out=dx[self.nv:])
        return dx

    # --- cost ---------------------------------------------------------------------------------------------------
    def _contacts(self, d: mujoco.MjData) -> list[Contact]:
        """Contacts the cost penalises: (own geom, point (3,), normal towards me (3,), dist m, margin m, weight) for
        geoms of other persons closer than ``collision_margin_m`` (L_collision) and floor contacts that penetrate
        (weight ``w_floor``: the planner avoids stamping through the soft floor contact)."""
        if d.ncon == 0:
            return []
        con = d.contact
        geom, dist = con.geom, con.dist
        kind = self._pair_kind[geom[:, 0], geom[:, 1]]
        hits = np.flatnonzero(dist < self._kind_threshold[kind])
        if len(hits) == 0:
            return []
        frame, pos = con.frame, con.pos
        out: list[Contact] = []
        for c in hits:
            g0, g1 = int(geom[c, 0]), int(geom[c, 1])
            mine_first = self._mine[g0]
            normal = frame[c, :3] * (-1.0 if mine_first else 1.0)  # from the other geom towards me
            margin, weight = ((0.0, self.s.w_floor) if kind[c] == _FLOOR_PAIR else
                              (self.s.collision_margin_m, self.s.w_collision))
            out.append((g0 if mine_first else g1, pos[c].copy(), normal, float(dist[c]), margin, weight))
        return out

    def _pose_costs(self, sites: np.ndarray, root_mat: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """Pose and velocity cost of knots ``start .. start + n - 1``: sites (n, 24, 3) m, root rotations
        (n, 3, 3), own qvel (n, 69) canonical order -> (n,)."""
        ref, k, s = self.ref, self.k, self.s
        steps = slice(self.start, self.start + len(sites))
        joints = ref.joints[k, steps]
        rel = sites[:, 1:] - sites[:, :1]
        if s.world_offsets:
            rel = rel - (joints[:, 1:] - joints[:, :1])
        else:
            rel = rel @ root_mat - ref.prel[k, steps]
        c = s.w_position * np.sum(rel ** 2, axis=(1, 2))
        c += s.w_root_position * np.sum((sites[:, 0] - joints[:, 0]) ** 2, axis=1)
        c += s.w_root_orientation * np.sum(_vee_skew(root_mat @ ref.root_mat[k, steps].transpose(0, 2, 1)) ** 2,
                                           axis=1)
        dv = qvel - ref.qvel[k, steps]
        return c + s.w_velocity * np.sum(dv * dv, axis=1)

    def _collision_cost(self, contacts: list) -> float:
        return sum(weight * (margin - dist) ** 2 for _, _, _, dist, margin, weight in contacts)

    def rollout(self, x0: np.ndarray, policy: Policy, horizon: int) -> Trajectory:
        m, d, nq = self.m, self.d, self.nq
        ref_u, lo, hi = self._window_bounds(horizon)
        d.qpos[:], d.qvel[:] = x0[:nq], x0[nq:]
        X = np.zeros((horizon + 1, nq + self.nv))
        U = np.zeros((horizon, self.nu))
        X[0] = x0
        body, site, root = self.idx.body, self.idx.site, self.idx.body[0]
        knots = Knots(np.zeros((horizon + 1, len(body), 3)), np.zeros((horizon + 1, len(body), 4)), [])
        sites = np.zeros((horizon + 1, len(site), 3))
        root_mat = np.zeros((horizon + 1, 9))
        for t in range(horizon + 1):
            self._set_mocap(d, t)
            if t < horizon:
                u = np.minimum(np.maximum(policy(t, X[t]), lo[t]), hi[t])  # np.clip, without its overhead
                U[t] = u
                d.ctrl[:] = u
                mujoco.mj_step(m, d)  # forward at X[t] (positions, contacts stay those of X[t]), then integrate
                X[t + 1, :nq], X[t + 1, nq:] = d.qpos, d.qvel
            else:
                mujoco.mj_fwdPosition(m, d)
            knots.contacts.append(self._contacts(d))
            knots.body_pos[t] = d.xpos[body]
            knots.body_quat[t] = d.xquat[body]
            sites[t] = d.site_xpos[site]
            root_mat[t] = d.xmat[root]
        du = U - ref_u
        cost = float(np.sum(self.w_ctrl * du * du))
        cost += float(np.sum(self._pose_costs(sites, root_mat.reshape(-1, 3, 3), X[:, nq:][:, self.idx.dof])))
        cost += sum(self._collision_cost(c) for c in knots.contacts)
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

    def derivative_knots(self, horizon: int) -> list[int]:
        """Knots (window indices, sorted) where :meth:`derivatives` takes transition Jacobians: every
        ``derivative_skip`` from the window start plus the last knot, or with ``derivative_reuse`` on the simulation
        steps that are multiples of it (so that the next windows meet the same steps again), plus the first and last
        knot when ``derivative_window_ends`` (or when no grid step falls in the window)."""
        skip = self.s.derivative_skip
        if not self.s.derivative_reuse:
            return sorted(set(range(0, horizon, skip)) | {horizon - 1})
        grid = set(range(-(-self.start // skip) * skip - self.start, horizon, skip))
        if self.s.derivative_window_ends or not grid:
            grid |= {0, horizon - 1}
        return sorted(grid)

    def _reusable(self, lin: Linearization, x: np.ndarray) -> bool:
        """Whether Jacobians taken at ``lin`` serve a knot at raw state ``x`` (``d_fd`` posed there): positions within
        ``derivative_reuse_tolerance`` and the same active contacts."""
        dq = np.zeros(self.nv)
        mujoco.mj_differentiatePos(self.m, dq, 1.0, lin.x[: self.nq], x[: self.nq])
        if np.max(np.abs(dq)) > self.s.derivative_reuse_tolerance:
            return False
        mujoco.mj_fwdPosition(self.m, self.d_fd)
        return active_contacts(self.d_fd) == lin.contacts

    def derivatives(self, traj: Trajectory) -> tuple[np.ndarray, np.ndarray]:
        """Transition Jacobians A (H, nx, nx), B (H, nx, nu) along ``traj`` (float32 with ``backward_float32``: the
        backward pass's precision, so it need not convert them; the knots themselves are taken in float64)."""
        m, d = self.m, self.d_fd
        horizon = traj.U.shape[0]
        knots = self.derivative_knots(horizon)
        knot_a = np.zeros((len(knots), self.nx, self.nx))
        knot_b = np.zeros((len(knots), self.nx, self.nu))
        reuse = self.s.derivative_reuse
        for i, t in enumerate(knots):
            step = self.start + t
            d.qpos[:], d.qvel[:] = traj.X[t, : self.nq], traj.X[t, self.nq:]
            d.ctrl[:] = traj.U[t]
            self._set_mocap(d, t)
            lin = self.linearizations.get(step) if reuse else None
            if lin is not None and self._reusable(lin, traj.X[t]):
                knot_a[i], knot_b[i] = lin.A, lin.B
                self.fd_reused += 1
                continue
            if self.analytic_b:
                mujoco.mj_forward(m, d)  # the constraint state at (x, u) that B is taken from
                control_jacobian(m, d, knot_b[i], self._rotations)
            elif reuse:
                mujoco.mj_fwdPosition(m, d)
            contacts = active_contacts(d) if reuse else b""
            mujoco.mjd_transitionFD(m, d, FD_EPS, False, knot_a[i], None if self.analytic_b else knot_b[i], None, None)
            self.fd_computed += 1
            if reuse:
                self.linearizations[step] = Linearization(traj.X[t].copy(), contacts, knot_a[i].copy(),
                                                          knot_b[i].copy())
        replace_outlier_knots(knot_a, knot_b)
        dtype = np.float32 if self.s.backward_float32 else np.float64
        A = np.empty((horizon, self.nx, self.nx), dtype=dtype)
        B = np.empty((horizon, self.nx, self.nu), dtype=dtype)
        A[knots], B[knots] = knot_a, knot_b
        interpolate_knots(A, B, knots)
        # without the window's ends among the knots, the nearest knot's Jacobians hold before the first / after the last
        A[: knots[0]], B[: knots[0]] = A[knots[0]], B[knots[0]]
        A[knots[-1] + 1:], B[knots[-1] + 1:] = A[knots[-1]], B[knots[-1]]
        return A, B
