"""Receding-horizon multi-person tracker: every ``replan_every`` mocap frames, ``iterations`` warm-started iLQR
iterations per person (block updates: each person against the others' current plans, the persons in parallel
processes, :class:`_PersonProcesses`, or threads); on the frames between, the previous plan shifted by a frame and
rolled out closed loop with its feedback gains is the plan. Then the first frame's controls (with the feedback
gains) are applied to the *joint* model of all persons, where the persons touch each other for real. The reference
is the fit made floor-consistent (:mod:`ringcap.physics.floor`), its servo targets carry a velocity feed-forward
(:func:`velocity_feedforward`).

Time: mocap frames at ``fps``; simulation steps of ``1 / (fps * substeps)`` s (``substeps`` from
``HumanoidSettings.timestep_s``); iLQR knots are simulation steps, horizon ``horizon_s``.
"""

from __future__ import annotations

import multiprocessing
import time
import traceback
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from multiprocessing.connection import Connection

import mujoco
import numpy as np

from ringcap.physics.humanoid import FLOOR_NAME, HumanoidModel, build_humanoids
from ringcap.physics.kinematics import body_segments, forward_poses
from ringcap.errors import StageError
from ringcap.physics.ilqr import Gains, SolverState, Trajectory, ilqr_iteration
from ringcap.physics.problem import Knots, PersonProblem, Reference
from ringcap.physics.floor import floor_consistent_qpos, lowest_point_z
from ringcap.physics.reference import SmplSequence, qvel_from_qpos, resample_qpos
from ringcap.physics.settings import PhysicsSettings

LIFT_CLEARANCE_M = 0.002
PARK_M = 100.0  # an absent person waits this far (plus 10 m per person) along the floor frame's x, contacts off


@dataclass
class PhysicsResult:
    """Simulated motion of K persons over T mocap frames (frame t = simulation time t / fps).

    Attributes:
        frames: (T,) bout frames; person_ids: (K,).
        qpos (K, T, 70), qvel (K, T, 69), ctrl (K, T, 69): canonical person coordinates (see humanoid.py), ctrl the
            last applied control before the frame (servo targets rad, residuals in [-1, 1] of their bound).
        joints: (K, T, 24, 3) m SMPL-24 joints, world.
        capsules: (K, T, 24, 2, 3) m capsule end points, world; radii (K, 24) m.
        residual_force_n (K, T), residual_torque_nm (K, T): magnitude of the root residual at the frame.
        body_weight_n: (K,) m g of each humanoid.
        penetration_mm (K, T): deepest overlap with another person's geoms (MuJoCo contact distance).
        floor_penetration_mm (K, T): deepest geom below the floor.
        n_contacts (K, T): contacts with other persons.
        lost (K, T): tracking lost at this frame (the person was reset to the reference).
        timings_s: seconds in derivatives, cost expansion, backward pass, rollouts, commit.
        reference_joints: (K, T, 24, 3) m the floor-consistent reference the tracker followed (see floor.py).
    """

    frames: np.ndarray
    person_ids: np.ndarray
    fps: float
    qpos: np.ndarray
    qvel: np.ndarray
    ctrl: np.ndarray
    joints: np.ndarray
    capsules: np.ndarray
    radii: np.ndarray
    residual_force_n: np.ndarray
    residual_torque_nm: np.ndarray
    body_weight_n: np.ndarray
    penetration_mm: np.ndarray
    floor_penetration_mm: np.ndarray
    n_contacts: np.ndarray
    lost: np.ndarray
    timings_s: dict[str, float] = field(default_factory=dict)
    reference_joints: np.ndarray | None = None
    plausibility: dict[str, np.ndarray] | None = None  # before / after per frame (metrics.per_frame_plausibility)
    # (4, 4) world -> floor frame: the arrays above are in the world when it is set by track_bout; the simulation
    # ran in the floor frame (floor z = 0); None: the arrays are in the frame the simulation ran in
    world_to_floor: np.ndarray | None = None
    present: np.ndarray | None = None  # (K, T) bool the person existed (was simulated) there; None: everywhere

    @property
    def falls(self) -> np.ndarray:
        """(K,) number of lost-tracking events (runs of lost frames)."""
        lost = self.lost.astype(np.int8)
        return (np.diff(lost, axis=1, prepend=0) > 0).sum(axis=1)


def substeps_for(fps: float, timestep_s: float) -> int:
    """Simulation steps per mocap frame (the step is then exactly 1 / (fps * substeps))."""
    return max(1, int(round(1.0 / (fps * timestep_s))))


def velocity_feedforward(model: HumanoidModel) -> np.ndarray:
    """(K, 63) s: per hinge servo, (kv + joint damping) / kp. A servo target ``q_ref + this * qdot_ref`` turns the
    position actuator's ``kp (u - q) - kv qdot`` (and the passive damping) into PD tracking of the reference,
    ``kp (q_ref - q) + kv (qdot_ref - qdot)``, instead of a servo that lags every fast move."""
    m = model.model
    out = np.zeros((len(model.index), 63))
    for k, ix in enumerate(model.index):
        act = ix.ctrl[:63]
        dof = m.actuator_trnid[act, 0]
        out[k] = (-m.actuator_biasprm[act, 2] + m.dof_damping[m.jnt_dofadr[dof]]) / m.actuator_gainprm[act, 0]
    return out


def build_reference(model: HumanoidModel, seq: SmplSequence, substeps: int, pad_steps: int,
                    floor_z_m: float = 0.0, flat_toes: bool = True, level_feet: bool = True,
                    smoothing_frames: float = 0.0, bend_legs: bool = True) -> Reference:
    """Reference of every person at simulation steps (from :func:`floor_consistent_qpos`, low-passed over
    ``smoothing_frames``), padded by holding the last frame for ``pad_steps``."""
    dt = model.model.opt.timestep
    qpos, qvel = [], []
    frames_qpos = floor_consistent_qpos(model, seq, floor_z_m, flat_toes, level_feet, smoothing_frames, bend_legs)
    for q in frames_qpos:
        q = resample_qpos(q, substeps)
        q = np.concatenate([q, np.repeat(q[-1:], pad_steps, axis=0)])
        v = qvel_from_qpos(q, dt)
        v[-pad_steps:] = 0.0
        qpos.append(q)
        qvel.append(v)
    qpos_a, qvel_a = np.stack(qpos), np.stack(qvel)
    n_persons, n_steps = qpos_a.shape[:2]
    poses = forward_poses(model, qpos_a, capsules=False)
    joints, root_mat = poses.joints, poses.root_mat
    prel = (joints[:, :, 1:] - joints[:, :, :1]) @ root_mat  # R^T (x - x_root), row form
    targets = qpos_a[..., 7:] + velocity_feedforward(model)[:, None] * qvel_a[..., 6:]
    ctrl = np.concatenate([targets, np.zeros((n_persons, n_steps, 6))], axis=-1)
    return Reference(qpos_a, qvel_a, ctrl, joints, prel, root_mat, poses.body_pos, poses.body_quat)


class Tracker:
    """The closed loop over one bout (see the module docstring); :meth:`run` returns a :class:`PhysicsResult`."""

    def __init__(self, model: HumanoidModel, seq: SmplSequence, fps: float, settings: PhysicsSettings) -> None:
        self.s = settings
        self.fps = fps
        self.seq = seq
        self.n_sub = substeps_for(fps, settings.humanoid.timestep_s)
        dt = 1.0 / (fps * self.n_sub)
        self.horizon = max(self.n_sub + 1, int(round(settings.tracking.horizon_s / dt)))
        self.full = model
        self.full.model.opt.timestep = dt
        self.K = len(model.persons)
        self.ref = build_reference(model, seq, self.n_sub, self.horizon + self.n_sub, 0.0,
                                   settings.tracking.flat_toes, settings.tracking.level_feet,
                                   settings.tracking.reference_smoothing_frames, settings.tracking.bend_legs)
        self.present = seq.present
        self.parked_steps = self._park_reference()
        self.blocks = []
        self.problems = []
        for k in range(self.K):
            block = build_humanoids(model.persons, settings.humanoid, mocap=[j != k for j in range(self.K)],
                                    collision_margin_m=settings.tracking.collision_margin_m)
            block.model.opt.timestep = dt
            self.blocks.append(block)
            self.problems.append(PersonProblem(block, k, self.ref, settings.tracking))
        self.d = mujoco.MjData(model.model)
        self.segments = [p.segments() for p in model.persons]
        self.solver = [SolverState(regularization=settings.tracking.regularization,
                                   float32=settings.tracking.backward_float32) for _ in range(self.K)]
        self.plans: list[Trajectory | None] = [None] * self.K
        self.gains: list[Gains | None] = [None] * self.K
        self.plan_start = [0] * self.K
        self.floor = mujoco.mj_name2id(model.model, mujoco.mjtObj.mjOBJ_GEOM, FLOOR_NAME)
        owner = np.full(model.model.ngeom, -1)
        for k, ix in enumerate(model.index):
            owner[ix.geom] = k
        self.geom_owner = owner
        self._contype = [model.model.geom_contype[ix.geom].copy() for ix in model.index]
        self._conaffinity = [model.model.geom_conaffinity[ix.geom].copy() for ix in model.index]
        self.timings = {"derivatives_s": 0.0, "cost_s": 0.0, "backward_s": 0.0, "rollouts_s": 0.0, "commit_s": 0.0}

    # --- presence -----------------------------------------------------------------------------------------------
    def _park_reference(self) -> np.ndarray:
        """(K, N) bool: the steps where a person waits parked, those between frames f and f + 1 where the person is
        absent at either. Its own reference there holds its nearest present pose (what a plan reaching past its
        last frame tracks); the others see it parked (:meth:`_other_poses`)."""
        step = np.arange(self.ref.qpos.shape[1])
        T = self.seq.n_frames
        lo, hi = np.minimum(step // self.n_sub, T - 1), np.minimum(-(-step // self.n_sub), T - 1)
        return ~(self.present[:, lo] & self.present[:, hi])

    def _parked_qpos(self, k: int, step: int) -> np.ndarray:
        q = self.ref.qpos[k, step].copy()
        q[0] += PARK_M + 10.0 * k
        return q

    def _set_contacts(self, k: int, on: bool) -> None:
        """Person k's geoms collide (their generated bits) or not at all (parked)."""
        m, ix = self.full.model, self.full.index[k]
        m.geom_contype[ix.geom] = self._contype[k] if on else 0
        m.geom_conaffinity[ix.geom] = self._conaffinity[k] if on else 0

    def _park(self, k: int, step: int) -> None:
        self._set_person(k, self._parked_qpos(k, step), np.zeros(69))
        self.d.ctrl[self.full.index[k].ctrl] = self.ref.ctrl[k, step]
        self._set_contacts(k, False)
        self.plans[k], self.gains[k] = None, None

    def _enter(self, k: int, step: int) -> None:
        """Person k appears at ``step``: the reference pose and velocity, lifted clear of the floor."""
        m, d, ix = self.full.model, self.d, self.full.index[k]
        self._set_contacts(k, True)
        self._set_person(k, self.ref.qpos[k, step], self.ref.qvel[k, step])
        mujoco.mj_kinematics(m, d)
        low = lowest_point_z(m, d, ix.geom)
        if low < LIFT_CLEARANCE_M:
            d.qpos[ix.qpos[2]] += LIFT_CLEARANCE_M - low
        self.plans[k], self.gains[k] = None, None

    # --- state plumbing -----------------------------------------------------------------------------------------
    def _person_state(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        ix = self.full.index[k]
        return self.d.qpos[ix.qpos].copy(), self.d.qvel[ix.dof].copy()

    def _set_person(self, k: int, qpos: np.ndarray, qvel: np.ndarray) -> None:
        ix = self.full.index[k]
        self.d.qpos[ix.qpos], self.d.qvel[ix.dof] = qpos, qvel

    def _initial_state(self) -> None:
        """Reference state at frame 0, each person lifted clear of the floor and pairs pushed apart horizontally
        until their capsules no longer overlap (the simulation cannot start inside a contact)."""
        m, d = self.full.model, self.d
        here = [k for k in range(self.K) if not self.parked_steps[k, 0]]
        for k in range(self.K):
            self._set_person(k, self.ref.qpos[k, 0], self.ref.qvel[k, 0])
            if k not in here:
                self._park(k, 0)
        mujoco.mj_kinematics(m, d)
        for k in here:
            ix = self.full.index[k]
            low = lowest_point_z(m, d, ix.geom)  # the floor frame: floor at z = 0
            if low < LIFT_CLEARANCE_M:
                d.qpos[ix.qpos[2]] += LIFT_CLEARANCE_M - low
        for _ in range(50):
            mujoco.mj_forward(m, d)
            depth = self._cross_depths()
            if depth.max() <= 0.0 or not here:
                break
            for k in here[1:]:
                away = d.qpos[self.full.index[k].qpos[:2]] - d.qpos[self.full.index[here[0]].qpos[:2]]
                away /= max(np.linalg.norm(away), 1e-9)
                d.qpos[self.full.index[k].qpos[:2]] += 0.005 * away
        mujoco.mj_forward(m, d)

    def _cross_depths(self) -> np.ndarray:
        """(K,) deepest cross-person penetration (m, positive = overlap) of each person in the current contacts."""
        depth = np.zeros(self.K)
        d = self.d
        if d.ncon == 0:
            return depth
        owner = self.geom_owner[d.contact.geom]
        cross = (owner[:, 0] >= 0) & (owner[:, 1] >= 0) & (owner[:, 0] != owner[:, 1])
        for c in np.nonzero(cross)[0]:
            for k in owner[c]:
                depth[k] = max(depth[k], -float(d.contact.dist[c]))
        return depth

    # --- planning -----------------------------------------------------------------------------------------------
    def _other_poses(self, k: int, start: int) -> dict[int, tuple[np.ndarray, np.ndarray]]:
        out = {}
        for j in range(self.K):
            if j == k:
                continue
            plan = self.plans[j]
            if plan is None:
                sl = slice(start, start + self.horizon + 1)
                pos, quat = self.ref.body_pos[j, sl].copy(), self.ref.body_quat[j, sl]
            else:
                offset = start - self.plan_start[j]  # the plan was made at an earlier step
                pos, quat = plan.extras.body_pos[offset:].copy(), plan.extras.body_quat[offset:]
            pos[self.parked_steps[j, start: start + len(pos)], :, 0] += PARK_M + 10.0 * j  # absent: far away
            out[j] = (pos, quat)
        return out

    def _plan_person(self, k: int, start: int, iterations: int, others: dict, qpos: np.ndarray, qvel: np.ndarray
                     ) -> dict[str, float]:
        """Person k's plan from step ``start`` and its state (qpos (70,), qvel (69,)) against ``others``' poses:
        sets ``plans[k]``, ``gains[k]``, ``plan_start[k]``; returns the seconds per phase."""
        problem = self.problems[k]
        problem.set_window(start, others)
        x0 = problem.state_from(qpos, qvel)
        plan, gains = self.plans[k], self.gains[k]
        order = problem._ctrl_order
        ref_u = self.ref.ctrl[k, start: start + self.horizon][:, order]
        t0 = time.perf_counter()
        if plan is None:
            nominal = problem.rollout(x0, lambda t, x: ref_u[t], self.horizon)
        else:
            # shift the previous plan to this start and roll it out closed loop from the current state
            sh = start - self.plan_start[k]
            U = np.concatenate([plan.U[sh:], ref_u[self.horizon - sh:]])
            Xp = plan.X[sh:]
            Kp = gains.K[sh:] if gains is not None else None

            def policy(t: int, x: np.ndarray) -> np.ndarray:
                if Kp is None or t >= len(Kp):
                    return U[t]
                return U[t] + Kp[t] @ problem.state_difference(x, Xp[t])
            nominal = problem.rollout(x0, policy, self.horizon)
        stats = {"rollouts_s": time.perf_counter() - t0, "derivatives_s": 0.0, "cost_s": 0.0, "backward_s": 0.0}
        new_gains = None
        if plan is not None and gains is not None:  # the shifted gains, kept unless an iteration makes new ones
            sh = start - self.plan_start[k]
            pad = lambda a: np.concatenate([a[sh:], np.zeros((sh,) + a.shape[1:])])  # noqa: E731
            new_gains = Gains(pad(gains.k), pad(gains.K))
        for _ in range(iterations):
            nominal, g, it = ilqr_iteration(problem, x0, nominal, self.solver[k])
            new_gains = g if g is not None else new_gains
            for key in ("derivatives_s", "cost_s", "backward_s", "rollouts_s"):
                stats[key] += getattr(it, key)
        self.plans[k] = nominal
        self.plan_start[k] = start
        self.gains[k] = new_gains if new_gains is not None and new_gains.K.shape[0] == self.horizon else None
        return stats

    def _plan(self, start: int, iterations: int, pool: "ThreadPoolExecutor | _PersonProcesses | None",
              active: list[int]) -> None:
        """Plan the ``active`` persons; one without a plan (just entered) gets ``first_iterations``."""
        others = {k: self._other_poses(k, start) for k in active}  # Jacobi: everyone sees the last plans
        count = {k: self.s.tracking.first_iterations if self.plans[k] is None else iterations for k in active}
        states = {k: self._person_state(k) for k in active}
        if isinstance(pool, _PersonProcesses):
            results = pool.plan(self, [(k, start, count[k], others[k], *states[k], self.plans[k] is None)
                                       for k in active])
        elif pool is None:
            results = [self._plan_person(k, start, count[k], others[k], *states[k]) for k in active]
        else:
            results = list(pool.map(lambda k: self._plan_person(k, start, count[k], others[k], *states[k]), active))
        for r in results:
            for key, value in r.items():
                self.timings[key] += value

    def _commit(self, active: list[int]) -> np.ndarray:
        """Apply the first frame of every active person's plan (with feedback) to the joint model; returns the last
        ctrl (K, 69) (zero for the others, parked)."""
        m, d = self.full.model, self.d
        applied = np.zeros((self.K, 69))
        for i in range(self.n_sub):
            for k in active:
                ix = self.full.index[k]
                problem, plan, gains = self.problems[k], self.plans[k], self.gains[k]
                assert plan is not None  # every active person was planned this frame
                qpos, qvel = self._person_state(k)
                x = problem.state_from(qpos, qvel)
                u = plan.U[i].copy()
                if gains is not None:
                    u += gains.K[i] @ problem.state_difference(x, plan.X[i])
                u = problem.clip(u, self.plan_start[k] + i)
                applied[k] = u[problem.idx.ctrl]
                d.ctrl[ix.ctrl] = applied[k]
            mujoco.mj_step(m, d)
        mujoco.mj_forward(m, d)
        return applied

    # --- the loop -----------------------------------------------------------------------------------------------
    def run(self) -> PhysicsResult:
        T, K = self.seq.n_frames, self.K
        m, d = self.full.model, self.d
        out = _Recorder(K, T)
        self._initial_state()
        out.record(self, 0, self.ref.ctrl[:, 0], np.zeros(K, dtype=bool))
        t_s = self.s.tracking
        pool: ThreadPoolExecutor | _PersonProcesses | None = None
        if t_s.threads > 1 and K > 1:
            if t_s.parallel == "processes" and "fork" in multiprocessing.get_all_start_methods():
                pool = _PersonProcesses(self, min(t_s.threads, K))
            else:
                pool = ThreadPoolExecutor(max_workers=min(t_s.threads, K))
        try:
            for f in range(T - 1):
                start, end = f * self.n_sub, (f + 1) * self.n_sub
                active = [k for k in range(K) if not self.parked_steps[k, start + 1]]
                if f == 0:
                    self._plan(start, t_s.first_iterations, pool, active)  # against the others' references ...
                    self._plan(start, t_s.first_iterations, pool, active)  # ... then against their first plans
                else:  # between re-plans the shifted plan, rolled out closed loop, is the plan
                    self._plan(start, t_s.iterations if f % t_s.replan_every == 0 else 0, pool, active)
                t0 = time.perf_counter()
                applied = self._commit(active)
                self.timings["commit_s"] += time.perf_counter() - t0
                for k in range(K):  # leavers and the absent wait parked, arrivals enter from the reference
                    if self.parked_steps[k, end]:
                        self._park(k, end)
                    elif k not in active:
                        self._enter(k, end)
                mujoco.mj_forward(m, d)
                lost = self._check_lost(end, [k for k in range(K) if not self.parked_steps[k, end]])
                out.record(self, f + 1, applied, lost)
        finally:
            if pool is not None:
                pool.shutdown()
        return out.result(self)

    def _check_lost(self, step: int, persons: list[int]) -> np.ndarray:
        """Flag ``persons`` whose joints drifted from the reference or whose root fell; reset them to the
        reference."""
        lost = np.zeros(self.K, dtype=bool)
        ts = self.s.tracking
        for k in persons:
            ix = self.full.index[k]
            joints = self.d.site_xpos[ix.site]
            err = float(np.linalg.norm(joints - self.ref.joints[k, step], axis=1).mean())
            fell = joints[0, 2] < ts.fall_height_frac * self.ref.joints[k, step, 0, 2]
            if err > ts.lost_position_error_m or fell or not np.all(np.isfinite(self.d.qpos[ix.qpos])):
                lost[k] = True
                self._set_person(k, self.ref.qpos[k, step], self.ref.qvel[k, step])
                self.plans[k], self.gains[k] = None, None
        if lost.any():
            mujoco.mj_forward(self.full.model, self.d)
        return lost


class _PersonProcesses:
    """The persons' planning in forked processes, so that their Python work does not share one interpreter lock
    (threads: the backward pass and the cost expansion ran ~1.7x slower beside each other than alone).

    Each process inherits the tracker as it is when the loop starts (models, reference; copy-on-write) and owns the
    persons k with ``k % n == i``: it keeps their full plans, gains and solver state, and runs the same
    :meth:`Tracker._plan_person`, so the motion is the threaded one exactly. A request carries what the tracker
    knows (the step, iterations, the others' poses, the person's state, whether its plan was dropped); the reply
    carries what the tracker reads: the plan's first frame of controls and states with their gains (the commit),
    the plan's body poses (the others' next plans) and the seconds per phase.
    """

    def __init__(self, tracker: "Tracker", n: int) -> None:
        ctx = multiprocessing.get_context("fork")
        self.n = n
        self.conns: list[Connection] = []
        self.procs = []
        for i in range(n):
            parent, child = ctx.Pipe()
            proc = ctx.Process(target=_serve_persons, args=(tracker, child), daemon=True, name=f"ringcap-physics-{i}")
            proc.start()
            child.close()
            self.conns.append(parent)
            self.procs.append(proc)

    def plan(self, tracker: "Tracker", requests: list[tuple]) -> list[dict[str, float]]:
        batches: list[list[tuple]] = [[] for _ in range(self.n)]
        for request in requests:
            batches[request[0] % self.n].append(request)
        for conn, batch in zip(self.conns, batches):
            if batch:
                conn.send(batch)
        stats = []
        for i, (conn, batch) in enumerate(zip(self.conns, batches)):
            if not batch:
                continue
            try:
                reply = conn.recv()
            except EOFError as exc:
                raise StageError(f"physics worker {i} died (exit code {self.procs[i].exitcode})") from exc
            if isinstance(reply, str):
                raise StageError(f"physics worker {i} failed:\n{reply}")
            for k, plan, gains, plan_start, timings in reply:
                tracker.plans[k], tracker.gains[k], tracker.plan_start[k] = plan, gains, plan_start
                stats.append(timings)
        return stats

    def shutdown(self) -> None:
        for conn in self.conns:
            try:
                conn.send(None)
            except (BrokenPipeError, OSError):
                pass
        for proc in self.procs:
            proc.join(timeout=10)
            if proc.is_alive():
                proc.terminate()
                proc.join()


def _serve_persons(tracker: "Tracker", conn: Connection) -> None:
    """A :class:`_PersonProcesses` worker's loop: plan each requested person, reply with what the tracker reads."""
    n_sub = tracker.n_sub
    while True:
        batch = conn.recv()
        if batch is None:
            break
        try:
            reply = []
            for k, start, iterations, others, qpos, qvel, dropped in batch:
                if dropped:  # the tracker parked, re-entered or reset the person: start afresh, as it does
                    tracker.plans[k], tracker.gains[k] = None, None
                timings = tracker._plan_person(k, start, iterations, others, qpos, qvel)
                plan, gains = tracker.plans[k], tracker.gains[k]
                assert plan is not None
                head = Trajectory(plan.X[: n_sub + 1].copy(), plan.U[:n_sub].copy(), plan.cost,
                                  Knots(plan.extras.body_pos, plan.extras.body_quat, []))
                reply.append((k, head, None if gains is None else Gains(gains.k[:n_sub].copy(),
                                                                         gains.K[:n_sub].copy()),
                              tracker.plan_start[k], timings))
        except Exception:  # noqa: BLE001  handed to the tracker, which raises it with the worker's traceback
            conn.send(traceback.format_exc())
            continue
        conn.send(reply)
    conn.close()


class _Recorder:
    """Collects per-frame outputs of the joint model."""

    def __init__(self, K: int, T: int) -> None:
        self.qpos = np.zeros((K, T, 70))
        self.qvel = np.zeros((K, T, 69))
        self.ctrl = np.zeros((K, T, 69))
        self.joints = np.zeros((K, T, 24, 3))
        self.capsules = np.zeros((K, T, 24, 2, 3))
        self.res_f = np.zeros((K, T))
        self.res_t = np.zeros((K, T))
        self.pen = np.zeros((K, T))
        self.floor = np.zeros((K, T))
        self.ncon = np.zeros((K, T), dtype=np.int64)
        self.lost = np.zeros((K, T), dtype=bool)

    def record(self, tr: Tracker, f: int, ctrl: np.ndarray, lost: np.ndarray) -> None:
        m, d = tr.full.model, tr.d
        depth = tr._cross_depths()
        owner = tr.geom_owner[d.contact.geom] if d.ncon else np.zeros((0, 2), dtype=np.int64)
        cross = (owner[:, 0] >= 0) & (owner[:, 1] >= 0) & (owner[:, 0] != owner[:, 1]) & (d.contact.dist < 0)
        for k, ix in enumerate(tr.full.index):
            self.qpos[k, f], self.qvel[k, f] = tr._person_state(k)
            self.ctrl[k, f] = ctrl[k]
            self.joints[k, f] = d.site_xpos[ix.site]
            self.capsules[k, f] = body_segments(d, ix.body, tr.segments[k][0])
            gear = m.actuator_gear[ix.ctrl[-6:], np.arange(6)]
            residual = ctrl[k, -6:] * gear
            self.res_f[k, f] = np.linalg.norm(residual[:3])
            self.res_t[k, f] = np.linalg.norm(residual[3:])
            self.pen[k, f] = depth[k] * 1000.0
            low = lowest_point_z(m, d, ix.geom)
            self.floor[k, f] = max(0.0, -low) * 1000.0
            self.ncon[k, f] = int(np.sum(cross & ((owner[:, 0] == k) | (owner[:, 1] == k))))
            self.lost[k, f] = lost[k]

    def result(self, tr: Tracker) -> PhysicsResult:
        radii = np.stack([seg[1] for seg in tr.segments])
        weight = np.array([ix.mass_kg * 9.81 for ix in tr.full.index])
        return PhysicsResult(tr.seq.frames.copy(), tr.seq.person_ids.copy(), tr.fps, self.qpos, self.qvel, self.ctrl,
                             self.joints, self.capsules, radii, self.res_f, self.res_t, weight, self.pen, self.floor,
                             self.ncon, self.lost, dict(tr.timings),
                             tr.ref.joints[:, :: tr.n_sub][:, : self.lost.shape[1]].copy(),
                             present=tr.present.copy())
