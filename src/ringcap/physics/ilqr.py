"""iLQR (iterative LQR, as in MuJoCo MPC: Howell et al. 2022) over a small dynamics/cost protocol.

One :func:`ilqr_iteration` linearises the dynamics and quadratises the cost around a nominal trajectory, runs the
Riccati backward pass (Levenberg-Marquardt regularisation of ``Quu``), then a forward line search over the
step size with the feedback policy ``u_t = U_t + alpha k_t + K_t (x_t - X_t)`` (the poster's
``Delta u_t = K_t Delta x_t + alpha k_t``). States may live on a manifold (free joints' quaternions): the problem
supplies the tangent-space difference; all matrices are in tangent coordinates of size ``nx``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Callable, Protocol

import numpy as np
import scipy.linalg

_LAPACK = {np.dtype(t): scipy.linalg.get_lapack_funcs(("potrf", "potri"), dtype=t) for t in (np.float64, np.float32)}
Policy = Callable[[int, np.ndarray], np.ndarray]

LINE_SEARCH = (1.0, 0.5, 0.25, 0.1, 0.03)
MAX_REGULARIZATION = 1e8


@dataclass
class Trajectory:
    """A rolled-out trajectory: states X (H+1, n_state) raw, controls U (H, nu), total cost, problem extras."""

    X: np.ndarray
    U: np.ndarray
    cost: float
    extras: Any = None


@dataclass
class CostExpansion:
    """Quadratic model of the cost along a trajectory, tangent coordinates.

    lx (H+1, nx), lu (H, nu), lxx (H+1, nx, nx), luu (H, nu, nu), lux (H, nu, nx); knot H is the terminal cost.
    """

    lx: np.ndarray
    lu: np.ndarray
    lxx: np.ndarray
    luu: np.ndarray
    lux: np.ndarray


class Problem(Protocol):
    """What iLQR needs from a dynamics + cost pair over a horizon of H knots."""

    nx: int
    nu: int

    def rollout(self, x0: np.ndarray, policy: Policy, horizon: int) -> Trajectory:
        """Simulate from raw state x0 applying ``policy(t, x_t)`` for t < horizon (clamping to limits)."""

    def derivatives(self, traj: Trajectory) -> tuple[np.ndarray, np.ndarray]:
        """Tangent transition Jacobians A (H, nx, nx), B (H, nx, nu) along ``traj``."""

    def cost_expansion(self, traj: Trajectory) -> CostExpansion:
        """Gradient and (Gauss-Newton) Hessian of the cost along ``traj``."""

    def state_difference(self, x: np.ndarray, x_ref: np.ndarray) -> np.ndarray:
        """Tangent difference x - x_ref (nx,)."""

    # Optional: ``position_step`` (None or (h, rows)): the step h s of a mechanical transition whose tangent state is
    # positions then velocities with q' = q + h v' except in the position ``rows``; the backward pass then uses
    # :class:`StepStructure`.


@dataclass
class Gains:
    """Feedback policy of the last backward pass: k (H, nu) feed-forward, K (H, nu, nx) feedback."""

    k: np.ndarray
    K: np.ndarray


@dataclass
class IterationStats:
    """Seconds spent per phase and what the iteration did."""

    derivatives_s: float = 0.0
    backward_s: float = 0.0
    rollouts_s: float = 0.0
    cost_s: float = 0.0
    alpha: float = 0.0
    improvement: float = 0.0
    regularization: float = 0.0
    rollouts: int = 0

    def add(self, other: "IterationStats") -> None:
        for name in ("derivatives_s", "backward_s", "rollouts_s", "cost_s", "rollouts"):
            setattr(self, name, getattr(self, name) + getattr(other, name))


@dataclass
class SolverState:
    """What persists between iterations and frames: the Levenberg-Marquardt regularisation."""

    regularization: float = 1e-4
    min_regularization: float = 1e-6
    stats: IterationStats = field(default_factory=IterationStats)
    float32: bool = False  # the backward pass in single precision (:func:`backward_pass`)


@dataclass(frozen=True)
class StepStructure:
    """The position half of a mechanical transition, ``q' = q + h v'`` in tangent coordinates (semi-implicit Euler,
    MuJoCo's integrators): with nv = nx / 2, ``A[:nv] = [I, 0] + h A[nv:] + P_S R_A`` and
    ``B[:nv] = h B[nv:] + P_S R_B``, where the correction rows S (a free joint's rotation: the quaternion's tangent
    is not additive) are few. So ``A = E + C GA`` and ``B = C GB`` with ``E = [[I, 0], [0, 0]]``, GA = [A[nv:]; R_A]
    (nv + S, nx), GB = [B[nv:]; R_B] and C = [[h I, P_S], [I, 0]] (nx, nv + S).

    Built by :meth:`of` from A and B themselves and the rows S, so the recursion that uses it
    (:func:`backward_pass`) equals the plain one to rounding; it halves the two (nx, nx, nx) products per knot.
    """

    h: float
    rows: np.ndarray  # (S,) indices into the position half
    GA: np.ndarray  # (H, nv + S, nx)
    GB: np.ndarray  # (H, nv + S, nu)

    @classmethod
    def of(cls, A: np.ndarray, B: np.ndarray, h: float, rows: np.ndarray) -> "StepStructure":
        """From A (H, nx, nx), B (H, nx, nu) and the position rows S whose coordinates do not add (the caller knows
        them: a free or ball joint's rotation); every other position row must be ``q' = q + h v'``."""
        nv = A.shape[1] // 2
        rows = np.asarray(rows, dtype=np.int64)
        RA = A[:, rows] - h * A[:, nv + rows]
        RA[:, np.arange(len(rows)), rows] -= 1.0
        RB = B[:, rows] - h * B[:, nv + rows]
        return cls(h, rows, np.concatenate([A[:, nv:], RA], axis=1), np.concatenate([B[:, nv:], RB], axis=1))


def _q_plain(at, bt, vx, vxx, lx, lu, lxx, luu, lux):
    vxx_a = vxx @ at
    return (lx + at.T @ vx, lu + bt.T @ vx, lxx + at.T @ vxx_a, luu + bt.T @ (vxx @ bt), lux + bt.T @ vxx_a)


def _q_structured(ga, gb, rows, h, vx, vxx, lx, lu, lxx, luu, lux):
    """The Q expansion of one knot through :class:`StepStructure` (ga, gb: its GA[t], GB[t]; C^T X is
    ``[h X[:nv] + X[nv:]; X[rows]]``)."""
    nv = vxx.shape[0] // 2
    ct = lambda x: np.concatenate([h * x[:nv] + x[nv:], x[rows]])  # noqa: E731  C^T x, rows of x
    vc = ct(vxx).T  # V C (nx, nv + S): V is symmetric
    vxx_a = vc @ ga  # V C GA ...
    vxx_a[:, :nv] += vxx[:, :nv]  # ... + V E
    cva, cvx = ct(vxx_a), ct(vx)
    qx = lx + ga.T @ cvx
    qx[:nv] += vx[:nv]
    qxx = lxx + ga.T @ cva
    qxx[:nv] += vxx_a[:nv]
    return qx, lu + gb.T @ cvx, qxx, luu + gb.T @ (ct(vc) @ gb), lux + gb.T @ cva


def backward_pass(A: np.ndarray, B: np.ndarray, c: CostExpansion, mu: float, dtype: type = np.float64,
                  structure: StepStructure | None = None) -> tuple[Gains, float, float] | None:
    """Riccati recursion -> (gains, expected linear and quadratic decrease terms), or None when ``Quu + mu I`` is
    not positive definite at some knot or the gains are not finite. ``dtype`` float32 runs the recursion in single
    precision (about 1.4x faster at nx = 138; the gains come back as float64). ``structure`` (of these A, B) takes
    the Q expansion through the mechanical step's structure (about 1.5x fewer operations, same result)."""
    horizon, nx, nu = B.shape
    dt = np.dtype(dtype)
    _potrf, _potri = _LAPACK[dt]
    if dt != A.dtype:
        A, B = A.astype(dt), B.astype(dt)
        c = CostExpansion(*(a.astype(dt) for a in (c.lx, c.lu, c.lxx, c.luu, c.lux)))
    if structure is not None:
        h, rows = dt.type(structure.h), structure.rows
        GA, GB = structure.GA.astype(dt, copy=False), structure.GB.astype(dt, copy=False)
    k = np.zeros((horizon, nu), dtype=dt)
    K = np.zeros((horizon, nu, nx), dtype=dt)
    vx, vxx = c.lx[horizon].copy(), c.lxx[horizon].copy()
    d1 = d2 = 0.0
    mu_t = dt.type(mu)
    reg = mu_t * np.eye(nu, dtype=dt)
    rhs = np.empty((nu, nx + 1), dtype=dt)
    below = np.tri(nu, k=-1, dtype=bool)
    for t in range(horizon - 1, -1, -1):
        terms = (vx, vxx, c.lx[t], c.lu[t], c.lxx[t], c.luu[t], c.lux[t])
        if structure is None:
            qx, qu, qxx, quu, qux = _q_plain(A[t], B[t], *terms)
        else:
            qx, qu, qxx, quu, qux = _q_structured(GA[t], GB[t], rows, h, *terms)
        # Cholesky (the positive-definiteness test), then the inverse and one product: for nu ~ 70 and nx + 1
        # right-hand sides that is 1.5x faster than potrs's triangular solves. The transpose is Fortran order
        # (no copy); quu is symmetric.
        chol, info = _potrf((quu + reg).T, lower=False, clean=False, overwrite_a=True)
        if info != 0:
            return None
        inv, info = _potri(chol, lower=False, overwrite_c=True)
        if info != 0:
            return None
        inv = np.where(below, inv.T, inv)  # potri fills the upper triangle
        rhs[:, 0], rhs[:, 1:] = qu, qux
        sol = inv @ rhs
        if not np.isfinite(sol).all():  # a NaN in the expansion passes the unchecked factorisation
            return None
        kt, Kt = -sol[:, 0], -sol[:, 1:]
        k[t], K[t] = kt, Kt
        # (quu + mu) [kt Kt] = -[qu qux] turns V = Q + K^T quu K + K^T qux + qux^T K (and likewise vx) into one
        # product: vxx = qxx + (qux - mu K)^T K, vx = qx + (qux - mu K)^T kt (the same algebra, 2 products fewer)
        w = qux - mu_t * Kt
        vx = qx + w.T @ kt
        vxx = qxx + w.T @ Kt
        vxx = 0.5 * (vxx + vxx.T)
        d1 += float(kt @ qu)
        d2 += float(-0.5 * kt @ (qu + mu_t * kt))  # 0.5 kt^T quu kt
    return Gains(k.astype(np.float64, copy=False), K.astype(np.float64, copy=False)), d1, d2


def ilqr_iteration(problem: Problem, x0: np.ndarray, nominal: Trajectory, state: SolverState
                   ) -> tuple[Trajectory, Gains | None, IterationStats]:
    """One iLQR iteration from the nominal trajectory (which must start at x0). Returns the accepted trajectory
    (the nominal itself when no step size lowers the cost), the gains used, and timings."""
    stats = IterationStats()
    horizon = nominal.U.shape[0]
    t0 = time.perf_counter()
    A, B = problem.derivatives(nominal)
    step = getattr(problem, "position_step", None)  # a mechanical problem's q' = q + h v' (StepStructure)
    structure = StepStructure.of(A, B, *step) if step is not None else None
    t1 = time.perf_counter()
    expansion = problem.cost_expansion(nominal)
    t2 = time.perf_counter()
    stats.derivatives_s, stats.cost_s = t1 - t0, t2 - t1
    result = None
    before = state.regularization
    while result is None:
        result = backward_pass(A, B, expansion, state.regularization, np.float32 if state.float32 else np.float64,
                               structure)
        if result is None:
            state.regularization = min(MAX_REGULARIZATION, max(state.regularization * 10.0, 1e-3))
            if state.regularization >= MAX_REGULARIZATION:
                break
    t3 = time.perf_counter()
    stats.backward_s = t3 - t2
    stats.regularization = state.regularization
    if result is None:
        # no regularisation makes this linearisation solvable: a defect of these derivatives, not a reason to
        # damp the next ones (left at the maximum, it took ~90 mocap frames to relax and tracking was lost)
        state.regularization = before
        return nominal, None, stats
    gains, _, _ = result
    best = nominal
    for alpha in LINE_SEARCH:
        def policy(t: int, x: np.ndarray, a: float = alpha) -> np.ndarray:
            return nominal.U[t] + a * gains.k[t] + gains.K[t] @ problem.state_difference(x, nominal.X[t])
        trial = problem.rollout(x0, policy, horizon)
        stats.rollouts += 1
        if np.isfinite(trial.cost) and trial.cost < nominal.cost:
            best, stats.alpha = trial, alpha
            stats.improvement = nominal.cost - trial.cost
            # an accepted step relaxes the regularisation (MJPC's schedule: contacts make the model's predicted
            # decrease a poor guide, so only failures tighten it)
            state.regularization = max(state.min_regularization, state.regularization * 0.5)
            break
    else:
        state.regularization = min(MAX_REGULARIZATION, state.regularization * 10.0)
    stats.rollouts_s = time.perf_counter() - t3
    state.stats.add(stats)
    return best, gains, stats


def solve(problem: Problem, x0: np.ndarray, U0: np.ndarray, iterations: int, state: SolverState | None = None,
          tolerance: float = 1e-9) -> tuple[Trajectory, Gains | None, SolverState]:
    """Roll out U0 (H, nu) open loop from x0, then run up to ``iterations`` iLQR iterations (stops when the
    relative improvement falls below ``tolerance``)."""
    state = state or SolverState()
    traj = problem.rollout(x0, lambda t, x: U0[t], U0.shape[0])
    gains = None
    for _ in range(iterations):
        traj_new, gains_new, stats = ilqr_iteration(problem, x0, traj, state)
        if gains_new is not None:
            gains = gains_new
        converged = stats.improvement <= tolerance * max(abs(traj.cost), 1e-12)
        traj = traj_new
        if converged and stats.alpha > 0:
            break
    return traj, gains, state
