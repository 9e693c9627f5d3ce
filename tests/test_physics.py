"""ringcap.physics: iLQR against known optima, the generated humanoids against the body model, cost gradients
against finite differences, the MJCF round trip and a few frames of the multi-person tracker."""

from dataclasses import replace

import mujoco
import numpy as np
import pyarrow as pa
import pytest
from scipy.spatial.transform import Rotation

from ringcap.body import forward_numpy, load_body_model, rest_joints, rest_vertices
from ringcap.io import ground_truth as gt
from ringcap.physics import (PHYSICS_SCHEMA, PhysicsSettings, SmplSequence, TrackingSettings, build_bout_model,
                             build_humanoids, perturb, person_body, physics_metrics, to_table, track_bout)
from ringcap.physics.floor import (TOES, bend_leg, floor_consistent_qpos, floor_lift, hinge_columns, lowest_point_z,
                                  smooth_qpos)
from ringcap.ground import floor_frame
from ringcap.physics.frame import invert, move_points, sequence_in_frame
from ringcap.physics.metrics import jitter_mm_s3
from ringcap.physics.ilqr import CostExpansion, SolverState, Trajectory, backward_pass, ilqr_iteration, solve
from ringcap.physics.mpc import build_reference
from ringcap.physics.problem import PersonProblem, replace_outlier_knots
from ringcap.physics.reference import person_qpos
from ringcap.qa.data import BoutData
from ringcap.qa.sections import physics_timeseries_section
from ringcap.qa.settings import QASettings
from support import two_boxer_sequence


@pytest.fixture(scope="module")
def body():
    return load_body_model()


@pytest.fixture(scope="module")
def bout(body):
    """A 0.3 s synthetic two-boxer bout as a gt_smpl table -> SmplSequence (ground truth)."""
    return two_boxer_sequence(body, 0.3, 3)


class LinearQuadratic:
    """x' = A x + B u, cost 1/2 sum (x - r)' Q (x - r) + u' R u, terminal Qf."""

    def __init__(self, A, B, Q, R, Qf, r):
        self.A, self.B, self.Q, self.R, self.Qf, self.r = A, B, Q, R, Qf, r
        self.nx, self.nu = A.shape[0], B.shape[1]

    def rollout(self, x0, policy, horizon):
        X, U = [x0], []
        for t in range(horizon):
            U.append(policy(t, X[-1]))
            X.append(self.A @ X[-1] + self.B @ U[-1])
        X, U = np.array(X), np.array(U)
        e = X - self.r
        cost = 0.5 * (np.einsum("ti,ij,tj->", e[:-1], self.Q, e[:-1]) + e[-1] @ self.Qf @ e[-1]
                      + np.einsum("ti,ij,tj->", U, self.R, U))
        return Trajectory(X, U, float(cost))

    def derivatives(self, traj):
        h = traj.U.shape[0]
        return np.repeat(self.A[None], h, 0), np.repeat(self.B[None], h, 0)

    def cost_expansion(self, traj):
        h = traj.U.shape[0]
        e = traj.X - self.r
        return CostExpansion(np.vstack([e[:-1] @ self.Q, e[-1] @ self.Qf]), traj.U @ self.R,
                             np.concatenate([np.repeat(self.Q[None], h, 0), self.Qf[None]]),
                             np.repeat(self.R[None], h, 0), np.zeros((h, self.nu, self.nx)))

    def state_difference(self, x, x_ref):
        return x - x_ref


def test_ilqr_reaches_the_linear_quadratic_optimum():
    rng = np.random.default_rng(0)
    nx, nu, h = 4, 2, 20
    A = np.eye(nx) + 0.1 * rng.normal(size=(nx, nx))
    B = rng.normal(size=(nx, nu))
    Q, R, r = np.diag([1.0, 2.0, 3.0, 4.0]), 0.1 * np.eye(nu), np.ones(nx)
    problem = LinearQuadratic(A, B, Q, R, 10 * Q, r)
    x0 = rng.normal(size=nx)
    traj, _, _ = solve(problem, x0, np.zeros((h, nu)), iterations=3)
    # the optimum of the same problem as one least-squares system over the stacked controls
    S = np.vstack([np.linalg.matrix_power(A, t) for t in range(h + 1)])
    M = np.zeros(((h + 1) * nx, h * nu))
    for t in range(h + 1):
        for j in range(t):
            M[t * nx:(t + 1) * nx, j * nu:(j + 1) * nu] = np.linalg.matrix_power(A, t - 1 - j) @ B
    Qb = np.kron(np.eye(h + 1), Q)
    Qb[-nx:, -nx:] = 10 * Q
    u_star = np.linalg.solve(M.T @ Qb @ M + np.kron(np.eye(h), R), M.T @ Qb @ (np.tile(r, h + 1) - S @ x0))
    np.testing.assert_allclose(traj.U.reshape(-1), u_star, atol=1e-6)


class Pendulum:
    """Torque-limited pendulum (angle 0 hanging), explicit Euler at 20 ms: swing up to angle pi."""

    nx, nu, dt = 2, 1, 0.02

    def step(self, x, u):
        th, w = x
        return np.array([th + self.dt * w, w + self.dt * (-9.81 * np.sin(th) + u[0])])

    def rollout(self, x0, policy, horizon):
        X, U = [x0], []
        for t in range(horizon):
            U.append(np.clip(policy(t, X[-1]), -5.0, 5.0))
            X.append(self.step(X[-1], U[-1]))
        X, U = np.array(X), np.array(U)
        cost = 1e-3 * float(np.sum(U ** 2)) + 100.0 * ((X[-1, 0] - np.pi) ** 2 + 0.1 * X[-1, 1] ** 2)
        return Trajectory(X, U, cost)

    def derivatives(self, traj):
        h = traj.U.shape[0]
        th = traj.X[:h, 0]
        A = np.zeros((h, 2, 2))
        A[:, 0, 0], A[:, 0, 1], A[:, 1, 1] = 1.0, self.dt, 1.0
        A[:, 1, 0] = -self.dt * 9.81 * np.cos(th)
        B = np.zeros((h, 2, 1))
        B[:, 1, 0] = self.dt
        return A, B

    def cost_expansion(self, traj):
        h = traj.U.shape[0]
        lx, lxx = np.zeros((h + 1, 2)), np.zeros((h + 1, 2, 2))
        lx[h] = 200.0 * np.array([traj.X[-1, 0] - np.pi, 0.1 * traj.X[-1, 1]])
        lxx[h] = np.diag([200.0, 20.0])
        return CostExpansion(lx, 2e-3 * traj.U, lxx, np.full((h, 1, 1), 2e-3), np.zeros((h, 1, 2)))

    def state_difference(self, x, x_ref):
        return x - x_ref


def test_ilqr_swings_a_torque_limited_pendulum_up():
    traj, _, _ = solve(Pendulum(), np.zeros(2), np.full((150, 1), 0.1), iterations=60)
    # gravity torque (9.81) exceeds the limit (5): reaching the top needs pumping, not a straight push
    assert abs(traj.X[-1, 0] - np.pi) < 0.1 and abs(traj.X[-1, 1]) < 0.5
    assert traj.U[:, 0].min() < 0 < traj.U[:, 0].max()  # it pumped back and forth


def test_outlier_derivative_knots_take_their_nearest_sound_neighbour():
    rng = np.random.default_rng(0)
    A, B = rng.normal(size=(5, 4, 4)), rng.normal(size=(5, 4, 2))
    A0, B0 = A.copy(), B.copy()
    assert replace_outlier_knots(A, B) == 0
    np.testing.assert_array_equal(A, A0)
    A[3, 1, 2] = 1e6  # a finite difference across a contact switch
    A[4, 0, 0] = np.nan
    assert replace_outlier_knots(A, B) == 2
    for t, src in ((3, 2), (4, 2)):
        np.testing.assert_array_equal(A[t], A0[src])
        np.testing.assert_array_equal(B[t], B0[src])
    np.testing.assert_array_equal(A[:3], A0[:3])


def test_an_unsolvable_linearisation_leaves_the_regularisation_as_it_was():
    # an indefinite control Hessian that no regularisation up to the maximum fixes (a NaN in the expansion)
    problem = LinearQuadratic(np.eye(2), np.eye(2), np.eye(2), np.eye(2), np.eye(2), np.zeros(2))
    broken = type("Broken", (), {})()
    broken.__dict__.update(vars(problem))
    for name in ("rollout", "derivatives", "state_difference"):
        setattr(broken, name, getattr(problem, name))
    broken.cost_expansion = lambda traj: replace(problem.cost_expansion(traj),
                                                 luu=np.full((traj.U.shape[0], 2, 2), np.nan))
    nominal = problem.rollout(np.ones(2), lambda t, x: np.zeros(2), 5)
    state = SolverState(regularization=1e-4)
    out, gains, _ = ilqr_iteration(broken, np.ones(2), nominal, state)
    assert out is nominal and gains is None
    assert state.regularization == 1e-4


def test_generated_joints_match_the_body_model(body, bout):
    persons = [person_body(body, b) for b in bout.betas]
    model = build_humanoids(persons)
    d = mujoco.MjData(model.model)
    for k, ix in enumerate(model.index):  # rest pose: identity root at the rest pelvis, zero hinges
        d.qpos[ix.qpos[:3]] = persons[k].rest_joints[0]
        d.qpos[ix.qpos[3:7]] = (1.0, 0.0, 0.0, 0.0)
    mujoco.mj_kinematics(model.model, d)
    for k, ix in enumerate(model.index):
        assert np.abs(d.site_xpos[ix.site] - rest_joints(body, bout.betas[k])).max() < 0.01
    for k, ix in enumerate(model.index):  # posed: SMPL parameters -> qpos reproduce the SMPL joints
        d.qpos[ix.qpos] = person_qpos(bout, k, persons[k])[-1]
    mujoco.mj_kinematics(model.model, d)
    for k, ix in enumerate(model.index):
        _, joints, _ = forward_numpy(body, bout.betas[k], bout.global_orient[k, -1:], bout.body_pose[k, -1:],
                                     bout.transl[k, -1:])
        assert np.abs(d.site_xpos[ix.site] - joints[0]).max() < 0.01


def test_torso_capsules_sit_on_the_torso_not_out_of_it(body):
    """The chest and back capsules end within 4 cm of their vertices' front and back (rest pose, facing +Z): a
    capsule around the surface vertices' centroid stood 4.6 cm out of the chest and 6.1 cm out of the upper back,
    so two boxers' capsules overlapped deeply in every clinch."""
    rng = np.random.default_rng(2)
    owner = np.asarray(body.weights).argmax(axis=1)
    for betas in (np.zeros(10), np.clip(rng.normal(0, 0.8, 10), -2, 2)):
        person = person_body(body, betas)
        verts = rest_vertices(body, betas)
        for j in (0, 3, 6, 9):  # pelvis, spine1, spine2, spine3
            ends = person.capsules[j] + person.rest_joints[j]
            z = verts[owner == j, 2]
            front, back = ends[:, 2].max() + person.radii[j], ends[:, 2].min() - person.radii[j]
            assert abs(front - z.max()) < 0.04 and abs(back - z.min()) < 0.04, (j, front - z.max(), back - z.min())


def test_masses_are_human_and_contacts_skip_self(body):
    rng = np.random.default_rng(1)
    persons = [person_body(body, np.clip(rng.normal(0, 0.8, 10), -2, 2)) for _ in range(4)]
    model = build_humanoids(persons)
    masses = [ix.mass_kg for ix in model.index]
    assert all(60.0 <= mass <= 100.0 for mass in masses), masses
    m = model.model
    collide = lambda a, b: bool((m.geom_contype[a] & m.geom_conaffinity[b]) | (m.geom_contype[b] & m.geom_conaffinity[a]))  # noqa
    g0, g1 = model.index[0].geom, model.index[1].geom
    floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    assert not collide(g0[3], g0[15]) and collide(g0[3], g1[15]) and collide(floor, g1[7])
    assert m.nq == 70 * 4 and m.nv == 69 * 4 and m.nu == 69 * 4


def test_mjcf_round_trips(body, bout):
    model = build_humanoids([person_body(body, b) for b in bout.betas])
    again = mujoco.MjModel.from_xml_string(model.to_xml())
    for name in ("nq", "nv", "nu", "ngeom", "nbody"):
        assert getattr(again, name) == getattr(model.model, name)
    np.testing.assert_allclose(again.body_mass, model.model.body_mass, rtol=1e-4)  # MJCF prints ~6 digits
    np.testing.assert_allclose(again.actuator_gainprm[:, 0], model.model.actuator_gainprm[:, 0], rtol=1e-4)


def _touching_problem(body, bout, settings: PhysicsSettings) -> tuple[PersonProblem, object, object]:
    """Person 0's tracking problem over frames 5-10 with person 1 moved into him (0.45 m apart, so that the
    collision term is active) as a mocap body, windowed at knot 3 -> (problem, reference, humanoid block)."""
    fit = replace(bout, transl=bout.transl.copy())
    fit.transl[1, :, :2] = fit.transl[0, :, :2] + 0.45 * (fit.transl[1, :, :2] - fit.transl[0, :, :2]) / np.linalg.norm(
        fit.transl[1, :, :2] - fit.transl[0, :, :2], axis=1, keepdims=True)
    full = build_bout_model(body, fit, settings)
    ref = build_reference(full, fit, 5, 10)
    block = build_humanoids(full.persons, settings.humanoid, mocap=[False, True])
    problem = PersonProblem(block, 0, ref, settings.tracking)
    problem.set_window(3, {1: (ref.body_pos[1, 3:5], ref.body_quat[1, 3:5])})
    return problem, ref, block


@pytest.mark.parametrize("world_offsets", [True, False])
def test_cost_gradient_matches_finite_differences(body, bout, world_offsets):
    settings = PhysicsSettings(tracking=TrackingSettings(world_offsets=world_offsets))
    problem, ref, block = _touching_problem(body, bout, settings)
    servo_ref = ref.ctrl[0, 3][problem._ctrl_order][problem.is_servo]
    wild = problem.clip(np.full(problem.nu, 10.0), 3)  # a wild target is held near the reference angle
    np.testing.assert_allclose(wild[problem.is_servo], servo_ref + settings.tracking.control_deviation_max_rad)
    assert np.all(wild[~problem.is_servo] == 1.0)  # residuals: their own [-1, 1] range
    rng = np.random.default_rng(2)
    x0 = problem.state_from(ref.qpos[0, 3], ref.qvel[0, 3] + rng.normal(0, 0.3, 69))
    x0[problem.idx.qpos[7:]] += rng.normal(0, 0.05, 63)  # off the reference, so every term has a gradient
    x0[problem.idx.qpos[2]] -= 0.015  # and into the floor, so the floor term has one too
    cost = lambda x: problem.rollout(x, lambda t, x_: None, 0).cost  # noqa: E731  (terminal knot only)
    traj = problem.rollout(x0, lambda t, x_: None, 0)
    margins = {c[4] for c in traj.extras.contacts[0]}
    assert margins == {0.0, settings.tracking.collision_margin_m}, "the test pose needs person and floor contacts"
    grad = problem.cost_expansion(traj).lx[0]
    h, nv = 1e-6, problem.nv
    fd = np.zeros(2 * nv)
    for i in range(2 * nv):
        dx = np.zeros(2 * nv)
        dx[i] = h
        xs = []
        for sign in (1.0, -1.0):
            x = x0.copy()
            mujoco.mj_integratePos(problem.m, x[:problem.nq], sign * dx[:nv], 1.0)
            x[problem.nq:] += sign * dx[nv:]
            xs.append(cost(x))
        fd[i] = (xs[0] - xs[1]) / (2 * h)
    # Gauss-Newton drops the orientation residual's second-order term: compare with a loose relative tolerance
    assert np.linalg.norm(grad - fd) <= 0.02 * np.linalg.norm(fd)


def test_derivatives_are_reused_while_the_state_moved_little(body, bout):
    tracking = TrackingSettings(derivative_skip=4, derivative_reuse_tolerance=0.02, derivative_window_ends=True)
    settings = PhysicsSettings(tracking=tracking)
    full = build_bout_model(body, bout, settings)
    ref = build_reference(full, bout, 5, 30)
    block = build_humanoids(full.persons, settings.humanoid, mocap=[False, True])
    problem = PersonProblem(block, 0, ref, tracking)
    H = 12
    window = lambda start: problem.set_window(start, {1: (ref.body_pos[1, start:], ref.body_quat[1, start:])})  # noqa
    window(6)
    assert problem.derivative_knots(H) == [0, 2, 6, 10, 11]  # steps 6, 8, 12, 16 (multiples of 4) and the last
    ref_u = ref.ctrl[0, :][:, problem._ctrl_order]
    x0 = problem.state_from(ref.qpos[0, 6], ref.qvel[0, 6])
    traj = problem.rollout(x0, lambda t, x: ref_u[6 + t], H)
    A, B = problem.derivatives(traj)
    assert (problem.fd_computed, problem.fd_reused) == (5, 0)
    A2, B2 = problem.derivatives(traj)  # the same states again: nothing recomputed, the same Jacobians
    assert (problem.fd_computed, problem.fd_reused) == (5, 5)
    np.testing.assert_array_equal(A2, A)
    np.testing.assert_array_equal(B2, B)
    # the knots between are interpolated linearly
    np.testing.assert_allclose(A[4], 0.5 * (A[2] + A[6]))
    # the next window (4 steps on) meets steps 12 and 16 again along the same trajectory: those are reused; its
    # own start (step 10, not on the grid), step 20 and its last (step 21) are new
    window(10)
    assert 6 not in problem.linearizations and 12 in problem.linearizations  # behind the window: dropped
    assert problem.derivative_knots(H) == [0, 2, 6, 10, 11]
    shifted = problem.rollout(traj.X[4], lambda t, x: traj.U[4 + t] if t < H - 4 else ref_u[10 + t], H)
    A_shifted, _ = problem.derivatives(shifted)
    assert (problem.fd_computed, problem.fd_reused) == (8, 7)
    np.testing.assert_array_equal(A_shifted[2], A[6])
    # a hinge moved by twice the tolerance: every knot linearised afresh, and differently
    moved = shifted.X.copy()
    moved[:, problem.idx.qpos[10]] += 2 * tracking.derivative_reuse_tolerance
    A_moved, _ = problem.derivatives(Trajectory(moved, shifted.U, shifted.cost, shifted.extras))
    assert (problem.fd_computed, problem.fd_reused) == (13, 7)
    assert not np.allclose(A_moved, A_shifted)
    # without reuse: every derivative_skip knots from the window start, nothing kept
    plain = PersonProblem(block, 0, ref, replace(tracking, derivative_reuse=False))
    plain.set_window(10, {1: (ref.body_pos[1, 10:], ref.body_quat[1, 10:])})
    assert plain.derivative_knots(H) == [0, 4, 8, 11]
    plain.derivatives(shifted)
    plain.derivatives(shifted)
    assert (plain.fd_computed, plain.fd_reused) == (8, 0) and not plain.linearizations


def test_track_bout_a_few_frames(body, bout):
    settings = PhysicsSettings(tracking=TrackingSettings(horizon_s=0.05, first_iterations=1, threads=1))
    fit = perturb(SmplSequence(bout.frames[:4], bout.person_ids, bout.betas, bout.global_orient[:, :4],
                               bout.body_pose[:, :4], bout.transl[:, :4]), np.random.default_rng(0), push_m=0.0)
    model = build_bout_model(body, fit, settings)
    result = track_bout(model, fit, 30.0, settings, bout="t")
    assert result.joints.shape == (2, 4, 24, 3) and np.all(np.isfinite(result.joints))
    # the start is lifted out of the floor the fit sank it into
    assert result.floor_penetration_mm[:, 0].max() < 1.0
    table = to_table(result)
    assert table.schema == PHYSICS_SCHEMA and table.num_rows == 8
    np.testing.assert_allclose(np.asarray(table["smpl24_m"][0].as_py()), result.joints[0, 0].reshape(-1))
    # before / after per frame: the fit was sunk 2 cm into the floor, the simulation starts on it
    kin_floor = np.asarray(table["kinematic_floor_penetration_mm"])
    assert kin_floor.min() > 10.0 and np.asarray(table["floor_penetration_mm"])[[0, 4]].max() < 1.0
    assert set(np.asarray(table["feet_in_contact"]).tolist()) <= {0, 1, 2, 3, 4}
    section = physics_timeseries_section(BoutData("t", "all", {}, physics=table), QASettings())
    assert section is not None and section.body_html.count("<svg") == 2 * 3  # 2 persons x 3 before/after plots
    assert physics_timeseries_section(BoutData("t", "all", {}), QASettings()) is None
    _, gt_joints, _ = zip(*[forward_numpy(body, fit.betas[k], bout.global_orient[k, :4], bout.body_pose[k, :4],
                                          bout.transl[k, :4]) for k in range(2)])
    metrics = physics_metrics(result, model, fit, np.stack(gt_joints))
    for key in ("mpjpe_ref_mm", "mpjpe_mm", "penetration_max_mm", "floor_penetration_max_mm", "falls",
                "residual_force_pct_median", "kinematic_penetration_max_mm", "kinematic_foot_skate_mm"):
        assert key in metrics
    assert metrics["mpjpe_ref_mm"] < 60.0 and metrics["falls"] == 0
    assert metrics["kinematic_floor_penetration_max_mm"] > metrics["floor_penetration_max_mm"]
    # the truth in the other person order (video bouts number persons by association): the same scores
    swapped = physics_metrics(result, model, fit, np.stack(gt_joints)[::-1])
    assert swapped["mpjpe_mm"] == pytest.approx(metrics["mpjpe_mm"]) and swapped["mpjpe_mm"] < 100.0
    assert swapped["kinematic_mpjpe_mm"] == pytest.approx(metrics["kinematic_mpjpe_mm"])
    # the reference the tracker followed, lifted out of the floor the fit was sunk 2 cm into: nearer the truth
    assert swapped["reference_mpjpe_mm"] == pytest.approx(metrics["reference_mpjpe_mm"])
    assert metrics["reference_mpjpe_mm"] < metrics["kinematic_mpjpe_mm"] - 5.0
    # acceleration error against a truth that is the simulation plus a known acceleration (2 m/s^2 along x for
    # person 0, 3 m/s^2 along z for person 1): exactly those, in mm/s^2; the fit's against the same truth differs
    t = np.arange(4) / 30.0
    bend = np.zeros((2, 4, 24, 3))
    bend[0, :, :, 0] = 0.5 * 2.0 * t[:, None] ** 2
    bend[1, :, :, 2] = 0.5 * 3.0 * t[:, None] ** 2
    accel = physics_metrics(result, model, fit, result.joints + bend)
    assert accel["per_person"]["0"]["accel_error_mm_s2"] == pytest.approx(2000.0)
    assert accel["per_person"]["1"]["accel_error_mm_s2"] == pytest.approx(3000.0)
    assert accel["accel_error_mm_s2"] == pytest.approx(2500.0)
    assert accel["kinematic_accel_error_mm_s2"] != pytest.approx(2500.0)
    assert accel["truth_jitter_mm_s3"] == pytest.approx(jitter_mm_s3(result.joints, 30.0))  # a parabola has no jerk
    # A truth whose second person is the referee: the overall figures are the boxer's, each role has its own,
    # and the referee is scored as a person like the boxer (the physics simulates him too).
    roles = physics_metrics(result, model, fit, result.joints + bend, gt_roles=("boxer", "referee"))
    assert roles["accel_error_mm_s2"] == pytest.approx(2000.0)
    assert roles["per_role"]["boxer"]["accel_error_mm_s2"] == pytest.approx(2000.0)
    assert roles["per_role"]["referee"]["accel_error_mm_s2"] == pytest.approx(3000.0)
    assert roles["per_role"]["referee"]["persons"] == 1
    assert roles["per_person"]["1"]["accel_error_mm_s2"] == pytest.approx(3000.0)
    assert "per_role" not in accel
    for key in ("jitter_mm_s3", "kinematic_jitter_mm_s3", "cop_overhang_mm_median",
                "kinematic_cop_overhang_mm_median", "residual_torque_nm_median"):
        assert np.isfinite(metrics[key]) and np.isfinite(metrics["per_person"]["1"][key])
    # the overall median lies between the persons' (it pools their frames)
    per = [metrics["per_person"][p]["kinematic_cop_overhang_mm_median"] for p in ("0", "1")]
    assert min(per) - 1e-9 <= metrics["kinematic_cop_overhang_mm_median"] <= max(per) + 1e-9


def test_jitter_is_the_mean_jerk_of_the_present_frames():
    t = np.arange(10) / 30.0
    joints = np.zeros((2, 10, 24, 3))
    joints[0, :, :, 1] = 0.4 * t[:, None] ** 3  # jerk 6 * 0.4 = 2.4 m/s^3
    joints[1, :, :, 0] = 5.0 * t[:, None] ** 2 + 1.0  # constant acceleration: no jerk
    assert jitter_mm_s3(joints, 30.0) == pytest.approx(1200.0)  # the mean of 2400 and 0
    assert jitter_mm_s3(joints[:1], 30.0) == pytest.approx(2400.0)
    joints[1, 5] = np.nan  # person 1 absent at frame 5: the 4 jerk samples spanning it do not count ...
    joints[1, 6:, :, 0] += 0.01  # ... nor does a 1 cm jump behind the gap (each sample that sees it spans frame 5)
    assert jitter_mm_s3(joints, 30.0) == pytest.approx(7 * 2400.0 / (7 + 3))
    assert jitter_mm_s3(joints, 60.0) == pytest.approx(8.0 * 7 * 2400.0 / (7 + 3))  # jerk scales with fps^3
    assert np.isnan(jitter_mm_s3(joints[:, :3], 30.0))  # no 4 frames: no jerk


def test_sequence_from_table_orders_persons_and_frames(bout):
    rows = []
    T = bout.n_frames
    for k in (1, 0):
        for t in range(T - 1, -1, -1):
            rows.append({"frame": t, "person_id": k, "betas": bout.betas[k].tolist(),
                         "global_orient": bout.global_orient[k, t].tolist(),
                         "body_pose": bout.body_pose[k, t].reshape(-1).tolist(), "transl": bout.transl[k, t].tolist()})
    seq = SmplSequence.from_table(pa.Table.from_pylist(rows))
    np.testing.assert_allclose(seq.transl, bout.transl)
    np.testing.assert_allclose(seq.body_pose, bout.body_pose)
    assert list(seq.person_ids) == [0, 1]


def test_floor_lift_is_smooth_and_never_below_the_raw_lift():
    rng = np.random.default_rng(4)
    lowest = np.concatenate([np.full(10, 0.01), -rng.uniform(0.0, 0.06, 15), np.full(10, 0.02)])
    lift = floor_lift(lowest)
    assert np.all(lift >= np.maximum(0.0, -lowest) - 1e-12)
    assert np.all(lift[:5] == 0.0) and np.all(lift[-5:] == 0.0)  # far from the sunk stretch nothing moves
    assert np.abs(np.diff(lift)).max() <= np.abs(np.diff(np.maximum(0.0, -lowest))).max()


def test_smooth_qpos_low_passes_and_keeps_unit_quaternions():
    rng = np.random.default_rng(5)
    t = np.arange(60) / 30.0
    q = np.zeros((60, 70))
    q[:, 0] = 0.5 * t  # a steady walk survives the filter (mode "nearest" keeps the ends close)
    q[:, 3:7] = Rotation.from_rotvec(np.outer(np.sin(t), [0.0, 0.0, 0.3])).as_quat(scalar_first=True)
    q[:, 7:] = np.sin(2.0 * t)[:, None] + rng.normal(0.0, 0.05, (60, 63))
    q[1::2, 3:7] *= -1.0  # the same rotations with flipped signs must not average to zero
    out = smooth_qpos(q, 1.0)
    np.testing.assert_allclose(np.linalg.norm(out[:, 3:7], axis=1), 1.0, atol=1e-12)
    angle = (Rotation.from_quat(out[:, 3:7], scalar_first=True).inv()
             * Rotation.from_quat(q[:, 3:7], scalar_first=True)).magnitude()
    assert angle.max() < 0.01
    np.testing.assert_allclose(out[5:-5, 0], q[5:-5, 0], atol=1e-9)
    rough = lambda a: np.abs(np.diff(a[:, 7:], 2, axis=0)).mean()  # noqa: E731
    assert rough(out) < 0.3 * rough(q)
    np.testing.assert_array_equal(smooth_qpos(q, 0.0), q)


def test_floor_consistent_reference_stands_on_the_floor(body, bout):
    # sink the fit 4 cm, pitch the feet and bend the toes: the reference must come back onto (not into) the floor
    fit = replace(bout, transl=bout.transl - np.array([0.0, 0.0, 0.04]), body_pose=bout.body_pose.copy())
    fit.body_pose[:, :, 9] = fit.body_pose[:, :, 10] = (0.5, 0.0, 0.0)  # toes (SMPL 10, 11)
    fit.body_pose[:, :, 7] += (0.4, 0.0, 0.0)  # right ankle (SMPL 8)
    model = build_bout_model(body, fit, PhysicsSettings())
    m, d = model.model, mujoco.MjData(model.model)
    for k, q in enumerate(floor_consistent_qpos(model, fit)):
        ix = model.index[k]
        raw = person_qpos(fit, k, model.persons[k])
        lows, standing = [], 0
        for t in range(len(q)):
            d.qpos[ix.qpos] = q[t]
            mujoco.mj_kinematics(m, d)
            lows.append(lowest_point_z(m, d, ix.geom))
            ankle = ix.body[8]
            if d.xpos[ankle, 2] - min(lows[-1], 0.0) < 0.09:  # a foot near the floor stands on its sole
                assert d.xmat[ankle].reshape(3, 3)[2, 1] > np.cos(np.radians(3.0))
                standing += 1
        assert standing > 0
        assert min(lows) >= -1e-6 and np.median(lows) < 0.01  # on the floor, not floating
        assert np.all(q[:, hinge_columns(TOES)] == 0.0)
        assert 0.02 < np.median(q[:, 2] - raw[:, 2]) < 0.06  # lifted by about the sink


def test_bend_leg_raises_the_ankle_with_the_hip_fixed():
    hip, knee, ankle = np.array([0.1, 0.0, 0.9]), np.array([0.12, 0.05, 0.5]), np.array([0.1, -0.02, 0.08])
    r_knee, r_hip = bend_leg(hip, knee, ankle, 0.06)
    for r in (r_knee, r_hip):
        np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    new_knee = hip + r_hip @ (knee - hip)
    new_ankle = new_knee + r_hip @ r_knee @ (ankle - knee)
    np.testing.assert_allclose(new_ankle, ankle + (0.0, 0.0, 0.06), atol=1e-9)
    # the knee bends in the leg's plane: its rotation axis is the plane's normal
    axis = Rotation.from_matrix(r_knee).as_rotvec()
    assert abs(axis @ (knee - hip)) < 1e-9 and abs(axis @ (ankle - knee)) < 1e-9
    # a target beyond the leg's reach is clamped, not a NaN
    assert np.all(np.isfinite(bend_leg(hip, knee, ankle, -1.0)[1]))


def test_one_foot_below_the_floor_bends_its_leg_instead_of_lifting_the_body(body, bout):
    # the fit sunk 3 cm with the right knee flexed (its foot in the air): only the left foot is below the floor
    fit = replace(bout, transl=bout.transl - np.array([0.0, 0.0, 0.03]), body_pose=bout.body_pose.copy())
    fit.body_pose[:, :, 4] = (1.2, 0.0, 0.0)  # right knee (SMPL 5)
    model = build_bout_model(body, fit, PhysicsSettings())
    m, d = model.model, mujoco.MjData(model.model)
    bent = floor_consistent_qpos(model, fit, bend_legs=True)
    lifted = floor_consistent_qpos(model, fit, bend_legs=False)
    for k, ix in enumerate(model.index):
        raw = person_qpos(fit, k, model.persons[k])
        lows = []
        for q in bent[k]:
            d.qpos[ix.qpos] = q
            mujoco.mj_kinematics(m, d)
            lows.append(lowest_point_z(m, d, ix.geom))
        assert min(lows) >= -1e-6 and np.median(lows) < 0.01
        assert np.median(bent[k][:, 2] - raw[:, 2]) < 0.005  # the body stays where the fit put it ...
        assert 0.02 < np.median(lifted[k][:, 2] - raw[:, 2]) < 0.05  # ... where lifting it would raise it 3 cm
        left_knee = hinge_columns((4,))
        assert np.median(bent[k][:, left_knee[0]] - raw[:, left_knee[0]]) > 0.05  # the left knee bends more


def test_qa_pairs_the_kinematic_figures_with_the_physics_ones():
    from ringcap.qa.sections import physics_before_after
    pairs = physics_before_after({"kinematic_foot_skate_mm": 27.0, "foot_skate_mm": 10.0, "kinematic_mpjpe_mm": 20.0,
                                  "mpjpe_mm": 25.0, "kinematic_only_mm": 1.0, "falls": 0})
    assert pairs == [("foot_skate_mm", 27.0, 10.0), ("mpjpe_mm", 20.0, 25.0)]


def test_reference_controls_make_the_servos_pd_trackers(body, bout):
    # on the reference (q = q_ref, qdot = qdot_ref) the servo force must cancel exactly the passive joint damping:
    # u_ref = q_ref + (kv + damping) / kp * qdot_ref turns kp (u - q) - kv qdot into kp (q_ref - q) + kv (...)
    model = build_bout_model(body, bout, PhysicsSettings())
    ref = build_reference(model, bout, 5, 10)
    m, d = model.model, mujoco.MjData(model.model)
    step = 7
    for k, ix in enumerate(model.index):
        d.qpos[ix.qpos], d.qvel[ix.dof], d.ctrl[ix.ctrl] = ref.qpos[k, step], ref.qvel[k, step], ref.ctrl[k, step]
    mujoco.mj_forward(m, d)
    ix = model.index[0]
    hinge_dof = ix.dof[6:]
    assert np.abs(ref.qvel[0, step, 6:]).max() > 0.1  # the test needs motion
    np.testing.assert_allclose(d.actuator_force[ix.ctrl[:63]], m.dof_damping[hinge_dof] * d.qvel[hinge_dof],
                               atol=1e-6)


def test_generator_compiles_extreme_shapes_with_proper_capsules():
    # Shapes a poor fit produced on a 160x120 px bout (one made the pelvis capsule degenerate before).
    from ringcap.physics.humanoid import MIN_CAPSULE_LENGTH_M, build_humanoids, person_body

    body = load_body_model()
    betas = np.array([[-2.846, 0.186, -0.211, -0.046, 0.347, 0.464, -0.089, -0.234, -0.023, 0.135],
                      [-2.407, -2.015, 0.605, 0.725, 1.049, -0.061, -0.032, -0.179, -0.051, 0.122]])
    persons = [person_body(body, b) for b in betas]
    for p in persons:
        length = np.linalg.norm(p.capsules[:, 1] - p.capsules[:, 0], axis=1)
        assert (length >= MIN_CAPSULE_LENGTH_M - 1e-12).all()
    model = build_humanoids(persons, PhysicsSettings().humanoid, collision_margin_m=0.01)
    assert len(model.persons) == 2


def _moved_world() -> np.ndarray:
    """(4, 4) old world -> the issue's other world: rotated 10 deg off vertical, turned 40 deg about it, the floor
    at z = -1.3 m."""
    out = np.eye(4)
    out[:3, :3] = (Rotation.from_euler("z", 40, degrees=True) * Rotation.from_euler("x", 10, degrees=True)).as_matrix()
    out[:3, 3] = [0.7, -2.1, -1.3]
    return out


def test_physics_gives_the_same_motion_in_a_moved_world_frame(body, bout):
    """The fit moved to another world frame, simulated in its floor frame (the same floor, another in-plane origin
    and x axis) and mapped back: the same joints (2 mm) and metrics (1 % or 0.5 mm).

    Exact only up to rounding and the friction pyramids' orientation, which the closed loop amplifies (a 1e-5 rad
    change of the input moves a 3 s bout's joints by a median 3-4 mm, up to 13-15 mm, with the default knots and
    with these): this 5-frame case keeps within 2 mm with derivatives every 8 knots and at the window's ends, and
    drifts 19 mm with the default's every 10 without the ends, so it pins those."""
    settings = PhysicsSettings(tracking=TrackingSettings(horizon_s=0.05, first_iterations=1, threads=1,
                                                         derivative_skip=8, derivative_window_ends=True))
    fit = perturb(SmplSequence(bout.frames[:5], bout.person_ids, bout.betas, bout.global_orient[:, :5],
                               bout.body_pose[:, :5], bout.transl[:, :5]), np.random.default_rng(1), push_m=0.0)
    model = build_bout_model(body, fit, settings)
    pelvis = np.stack([p.rest_joints[0] for p in model.persons])
    w2f = floor_frame(np.array([0.0, 0.0, 1.0]), 0.0, fit.transl[:, 0].mean(axis=0))
    original = track_bout(model, fit, 30.0, settings, world_to_floor=w2f)
    world = _moved_world()
    turn = np.eye(4)  # the moved bout's floor frame: the same floor, origin and x axis elsewhere in it
    turn[:3, :3] = Rotation.from_euler("z", 25, degrees=True).as_matrix()
    turn[:3, 3] = [0.4, -0.3, 0.0]
    moved = track_bout(model, sequence_in_frame(fit, world, pelvis), 30.0, settings,
                       world_to_floor=turn @ w2f @ invert(world))
    assert np.isclose(moved.world_to_floor[2, 3] - (turn @ w2f @ invert(world))[2, 3], 0.0)
    back = move_points(moved.joints, invert(world))
    assert np.abs(back - original.joints).max() < 0.002
    assert np.abs(move_points(moved.qpos[..., :3], invert(world)) - original.qpos[..., :3]).max() < 0.002
    # the table is in the bout's world: its joints are the moved ones
    np.testing.assert_allclose(np.asarray(to_table(moved)["smpl24_m"][0].as_py()), moved.joints[0, 0].reshape(-1))
    a = physics_metrics(original, model, fit)
    b = physics_metrics(moved, model, sequence_in_frame(fit, world, pelvis))
    for key in ("mpjpe_ref_mm", "reference_correction_mm", "floor_penetration_max_mm", "foot_skate_mm",
                "kinematic_floor_penetration_max_mm", "penetration_max_mm", "residual_force_pct_median"):
        assert b[key] == pytest.approx(a[key], rel=0.01, abs=0.5), key
    assert a["falls"] == b["falls"] == 0
    assert a["kinematic_floor_penetration_max_mm"] > 10.0  # the fit was sunk 2 cm: the floor is where it should be
    # in the moved world's own z the same fit floats or sinks by metres: the metrics measure in the floor frame
    assert np.abs(move_points(fit.transl, world)[..., 2] - fit.transl[..., 2]).max() > 0.5


def test_people_who_come_and_go(body, bout):
    """Person 1 absent for a stretch, a third person present for the second half: simulated over their frames,
    parked (no contact) elsewhere, no fall, metrics over present frames, per person."""
    T = 8
    sl = slice(0, T)
    third = lambda a: a[:1, sl]  # noqa: E731  (the first boxer's motion, 3 m away)
    transl = np.concatenate([bout.transl[:, sl], third(bout.transl) + np.array([3.0, 0.0, 0.0])])
    present = np.ones((3, T), dtype=bool)
    present[1, 2:5] = False  # out of view for three frames
    present[2, :4] = False  # walks in at frame 4
    hold = lambda a: a.copy()  # noqa: E731
    fit = SmplSequence(bout.frames[sl], np.array([0, 1, 7]), np.concatenate([bout.betas, bout.betas[:1]]),
                       np.concatenate([bout.global_orient[:, sl], third(bout.global_orient)]),
                       np.concatenate([bout.body_pose[:, sl], third(bout.body_pose)]), hold(transl), present)
    # the fit's table has no rows for absent persons: from_table gives the same mask
    rows = [{"frame": int(f), "person_id": int(fit.person_ids[k]), "betas": fit.betas[k].tolist(),
             "global_orient": fit.global_orient[k, t].tolist(), "body_pose": fit.body_pose[k, t].reshape(-1).tolist(),
             "transl": fit.transl[k, t].tolist()} for k in range(3) for t, f in enumerate(fit.frames) if present[k, t]]
    table_fit = SmplSequence.from_table(pa.Table.from_pylist(rows))
    np.testing.assert_array_equal(table_fit.present, present)
    np.testing.assert_allclose(table_fit.transl[1, 2], fit.transl[1, 1])  # absent frames hold the nearest present
    np.testing.assert_allclose(table_fit.transl[2, 0], fit.transl[2, 4])
    settings = PhysicsSettings(tracking=TrackingSettings(horizon_s=0.05, first_iterations=1, threads=1))
    model = build_bout_model(body, table_fit, settings)
    result = track_bout(model, table_fit, 30.0, settings, bout="t")
    assert np.all(np.isfinite(result.joints))
    here = result.joints[present]
    assert np.abs(here[..., :2]).max() < 20.0  # present persons are in the ring, not parked
    reference = result.reference_joints
    err = np.linalg.norm(result.joints - reference, axis=-1).mean(axis=-1)  # (K, T) m
    assert err[present].max() < 0.1  # entering (frames 4 and 5 of persons 2 and 1) without an explosion
    table = to_table(result)
    assert table.num_rows == int(present.sum())
    assert sorted(set(zip(table["person_id"].to_pylist(), table["frame"].to_pylist()))) == sorted(
        (int(fit.person_ids[k]), int(f)) for k in range(3) for t, f in enumerate(fit.frames) if present[k, t])
    metrics = physics_metrics(result, model, table_fit)
    assert metrics["falls"] == 0 and metrics["present_frames"] == int(present.sum())
    assert metrics["floor_penetration_max_mm"] < 5.0 and metrics["penetration_max_mm"] < 5.0
    assert set(metrics["per_person"]) == {"0", "1", "7"}
    assert [metrics["per_person"][p]["present_frames"] for p in ("0", "1", "7")] == [8, 5, 4]
    for figures in metrics["per_person"].values():
        assert figures["mpjpe_ref_mm"] < 60.0 and figures["falls"] == 0


def _textbook_backward_pass(A, B, c, mu):
    """The Riccati recursion term by term (Tassa et al. 2012, regularised Quu), for comparison."""
    horizon, nx, nu = B.shape
    vx, vxx = c.lx[horizon], c.lxx[horizon]
    k, K = np.zeros((horizon, nu)), np.zeros((horizon, nu, nx))
    for t in range(horizon - 1, -1, -1):
        qx, qu = c.lx[t] + A[t].T @ vx, c.lu[t] + B[t].T @ vx
        qxx, quu = c.lxx[t] + A[t].T @ vxx @ A[t], c.luu[t] + B[t].T @ vxx @ B[t]
        qux = c.lux[t] + B[t].T @ vxx @ A[t]
        inv = np.linalg.inv(quu + mu * np.eye(nu))
        k[t], K[t] = -inv @ qu, -inv @ qux
        vx = qx + K[t].T @ quu @ k[t] + K[t].T @ qu + qux.T @ k[t]
        vxx = qxx + K[t].T @ quu @ K[t] + K[t].T @ qux + qux.T @ K[t]
    return k, K


@pytest.mark.parametrize("mu", [1e-6, 1e-2, 3.0])
def test_backward_pass_matches_the_textbook_recursion_in_double_and_single_precision(mu):
    rng = np.random.default_rng(4)
    H, nx, nu = 12, 8, 3
    A, B = np.eye(nx) + 0.1 * rng.normal(size=(H, nx, nx)), 0.3 * rng.normal(size=(H, nx, nu))
    L = rng.normal(size=(H + 1, nx, nx))
    expansion = CostExpansion(rng.normal(size=(H + 1, nx)), rng.normal(size=(H, nu)),
                              L @ L.transpose(0, 2, 1) + np.eye(nx), np.tile(2.0 * np.eye(nu), (H, 1, 1)),
                              0.1 * rng.normal(size=(H, nu, nx)))
    k_ref, K_ref = _textbook_backward_pass(A, B, expansion, mu)
    gains, d1, _ = backward_pass(A, B, expansion, mu)
    np.testing.assert_allclose(gains.k, k_ref, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(gains.K, K_ref, rtol=1e-9, atol=1e-12)
    single, d1_single, _ = backward_pass(A, B, expansion, mu, np.float32)
    assert single.K.dtype == np.float64  # handed back in double precision
    scale = np.abs(K_ref).max()
    assert np.abs(single.K - K_ref).max() < 1e-4 * scale and np.abs(single.k - k_ref).max() < 1e-4 * np.abs(k_ref).max()
    assert abs(d1_single - d1) < 1e-4 * abs(d1)


def test_knots_off_the_window_ends_hold_the_nearest_grid_knot(body, bout):
    tracking = TrackingSettings(derivative_skip=4, derivative_window_ends=False)
    settings = PhysicsSettings(tracking=tracking)
    full = build_bout_model(body, bout, settings)
    ref = build_reference(full, bout, 5, 30)
    block = build_humanoids(full.persons, settings.humanoid, mocap=[False, True])
    problem = PersonProblem(block, 0, ref, tracking)
    ends = PersonProblem(block, 0, ref, replace(tracking, derivative_window_ends=True))
    H = 12
    for p in (problem, ends):
        p.set_window(6, {1: (ref.body_pos[1, 6:], ref.body_quat[1, 6:])})
    assert problem.derivative_knots(H) == [2, 6, 10] and ends.derivative_knots(H) == [0, 2, 6, 10, 11]
    ref_u = ref.ctrl[0, :][:, problem._ctrl_order]
    traj = problem.rollout(problem.state_from(ref.qpos[0, 6], ref.qvel[0, 6]), lambda t, x: ref_u[6 + t], H)
    A, B = problem.derivatives(traj)
    A_ends, _ = ends.derivatives(traj)
    assert problem.fd_computed == 3 and ends.fd_computed == 5
    for t in (0, 1):  # before the first grid knot: its Jacobians
        np.testing.assert_array_equal(A[t], A[2])
        np.testing.assert_array_equal(B[t], B[2])
    np.testing.assert_array_equal(A[11], A[10])
    np.testing.assert_allclose(A[4], 0.5 * (A[2] + A[6]))
    for t in (2, 6, 10):  # the grid knots are the full finite differences there, with or without the ends
        np.testing.assert_array_equal(A[t], A_ends[t])
    d = mujoco.MjData(problem.m)  # ... and mjd_transitionFD at that state
    d.qpos[:], d.qvel[:], d.ctrl[:] = traj.X[6, : problem.nq], traj.X[6, problem.nq:], traj.U[6]
    problem._set_mocap(d, 6)
    A6, B6 = np.zeros((problem.nx, problem.nx)), np.zeros((problem.nx, problem.nu))
    mujoco.mjd_transitionFD(problem.m, d, 1e-6, False, A6, B6, None, None)
    np.testing.assert_allclose(A[6], A6, atol=1e-9)
    np.testing.assert_allclose(B[6], B6, atol=1e-5 * np.abs(B6).max())  # B in closed form (test_physics_derivatives)
    single = PersonProblem(block, 0, ref, replace(tracking, backward_float32=True))  # handed over in float32
    single.set_window(6, {1: (ref.body_pos[1, 6:], ref.body_quat[1, 6:])})
    A32, B32 = single.derivatives(traj)
    assert A32.dtype == B32.dtype == np.float32
    np.testing.assert_array_equal(A32[[2, 6, 10]], A[[2, 6, 10]].astype(np.float32))  # the knots: rounded once
    np.testing.assert_allclose(A32, A, rtol=1e-5, atol=1e-6 * np.abs(A).max())  # between: interpolated in float32
    np.testing.assert_array_equal(B32[2], B[2].astype(np.float32))
    # a window too short for any grid step takes its ends after all
    problem.set_window(9, {1: (ref.body_pos[1, 9:], ref.body_quat[1, 9:])})
    assert problem.derivative_knots(3) == [0, 2]


def test_cost_contacts_are_the_pairs_with_another_person_or_the_floor(body, bout):
    settings = PhysicsSettings()
    problem, ref, block = _touching_problem(body, bout, settings)
    d = problem.d
    x = problem.state_from(ref.qpos[0, 3], ref.qvel[0, 3])
    d.qpos[:], d.qvel[:] = x[: problem.nq], x[problem.nq:]
    d.qpos[problem.idx.qpos[2]] -= 0.015  # into the floor
    problem._set_mocap(d, 0)
    mujoco.mj_fwdPosition(problem.m, d)
    got = problem._contacts(d)
    mine, others = set(problem.idx.geom.tolist()), set(block.index[1].geom.tolist())
    expected = []
    for c in range(d.ncon):  # by the definitions, one contact at a time
        g0, g1, dist = int(d.contact.geom[c, 0]), int(d.contact.geom[c, 1]), float(d.contact.dist[c])
        own = g0 if g0 in mine else g1 if g1 in mine else None
        other = g1 if own == g0 else g0
        if own is not None and other in others and dist < settings.tracking.collision_margin_m:
            expected.append((own, dist, settings.tracking.collision_margin_m))
        elif own is not None and other == problem.floor and dist < 0.0:
            expected.append((own, dist, 0.0))
    assert {m for _, _, m in expected} == {0.0, settings.tracking.collision_margin_m}  # both kinds present
    assert [(g, dist, margin) for g, _, _, dist, margin, _ in got] == expected


def test_ground_truth_for_physics_keeps_the_referee_and_drops_the_crowd(tmp_path):
    from ringcap.physics.io import read_ground_truth_smpl24

    frames = np.arange(10, 16)
    rows = [(f, p, role) for f in frames for p, role in ((0, "boxer"), (1, "boxer"), (3, "other"))]
    rows += [(f, 2, "referee") for f in frames[2:]]  # the referee enters two frames late
    frame, person, role = (np.array(c) for c in zip(*rows))
    smpl24 = (person * 10.0 + frame * 0.1)[:, None, None] * np.ones((1, 24, 3))
    table = gt.joints3d_table(frame, person, smpl24, np.zeros((len(rows), 17, 3)), role)
    gt.write_ground_truth(table, tmp_path / "joints3d.parquet", gt.KIND_JOINTS3D, {"fps": 30.0})
    fit = SmplSequence(frames, np.array([5, 6]), np.zeros((2, 10)), np.zeros((2, 6, 3)), np.zeros((2, 6, 23, 3)),
                       np.zeros((2, 6, 3)))
    joints, roles = read_ground_truth_smpl24(tmp_path, fit)
    assert roles == ("boxer", "boxer", "referee") and joints.shape == (3, 6, 24, 3)
    np.testing.assert_allclose(joints[2, 2:, 0, 0], 20.0 + frames[2:] * 0.1)
    assert np.isnan(joints[2, :2]).all() and np.isfinite(joints[:2]).all()
    # a boxer missing from one of the fit's frames: no truth to score against
    longer = replace(fit, frames=np.arange(10, 17), global_orient=np.zeros((2, 7, 3)),
                     body_pose=np.zeros((2, 7, 23, 3)), transl=np.zeros((2, 7, 3)))
    assert read_ground_truth_smpl24(tmp_path, longer) is None
