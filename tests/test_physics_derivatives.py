"""The tracker's derivative shortcuts against what they replace: the closed-form control Jacobian against MuJoCo's
finite differences, the structured Riccati recursion against the plain one."""

import copy
from dataclasses import replace

import mujoco
import numpy as np
import pytest

from ringcap.body import load_body_model
from ringcap.physics import PhysicsSettings, build_bout_model
from ringcap.physics.humanoid import build_humanoids
from ringcap.physics.ilqr import CostExpansion, StepStructure, backward_pass
from ringcap.physics.jacobians import control_jacobian, unsupported_reason
from ringcap.physics.mpc import build_reference
from ringcap.physics.problem import PersonProblem
from support import two_boxer_sequence


@pytest.fixture(scope="module")
def touching():
    """Person 0's problem on a 0.3 s two-boxer bout, person 1 (mocap) moved to 0.45 m of him, and a state off the
    reference, pushed 15 mm into the floor: floor and cross-person contacts both make force
    -> (problem, ref, x0, block)."""
    body = load_body_model()
    fit = two_boxer_sequence(body, 0.3, 3)
    gap = fit.transl[1, :, :2] - fit.transl[0, :, :2]
    fit.transl[1, :, :2] = fit.transl[0, :, :2] + 0.45 * gap / np.linalg.norm(gap, axis=1, keepdims=True)
    settings = PhysicsSettings()
    full = build_bout_model(body, fit, settings)
    ref = build_reference(full, fit, 5, 10)
    block = build_humanoids(full.persons, settings.humanoid, mocap=[False, True])
    problem = PersonProblem(block, 0, ref, settings.tracking)
    problem.set_window(3, {1: (ref.body_pos[1, 3:5], ref.body_quat[1, 3:5])})
    rng = np.random.default_rng(2)
    x0 = problem.state_from(ref.qpos[0, 3], ref.qvel[0, 3] + rng.normal(0, 0.3, 69))
    x0[problem.idx.qpos[7:]] += rng.normal(0, 0.05, 63)
    x0[problem.idx.qpos[2]] -= 0.015
    return problem, ref, x0, block


def _posed(problem, x, u):
    d = mujoco.MjData(problem.m)
    d.qpos[:], d.qvel[:], d.ctrl[:] = x[: problem.nq], x[problem.nq:], u
    problem._set_mocap(d, 0)
    mujoco.mj_forward(problem.m, d)
    return d


def test_the_closed_form_control_jacobian_is_the_finite_difference_one_in_contact(touching):
    problem, ref, x0, block = touching
    m = problem.m
    assert unsupported_reason(m) is None and problem.analytic_b
    u = ref.ctrl[0, 3][problem._ctrl_order]
    d = _posed(problem, x0, u)
    owner = problem.geom_owner[d.contact.geom[: d.ncon]]
    assert np.any(owner == -1) and np.any(owner == 1)  # the floor and the other person both touch him
    assert np.any(d.efc_force[: d.nefc] != 0)
    B_fd = np.zeros((problem.nx, problem.nu))
    mujoco.mjd_transitionFD(m, d, 1e-6, True, None, B_fd, None, None)
    B = control_jacobian(m, d)
    scale = np.abs(B_fd).max()
    np.testing.assert_allclose(B, B_fd, atol=1e-5 * scale)
    # lifted 5 m (no contact) the same formula follows the finite difference too, and the two differ: the
    # constraint Hessian carries the contacts
    lifted = x0.copy()
    lifted[problem.idx.qpos[2]] += 5.0
    free = _posed(problem, lifted, u)
    assert free.nefc == 0
    B_free = np.zeros_like(B_fd)
    mujoco.mjd_transitionFD(m, free, 1e-6, True, None, B_free, None, None)
    np.testing.assert_allclose(control_jacobian(m, free), B_free, atol=1e-6 * np.abs(B_free).max())
    assert np.abs(B_free - B_fd).max() > 0.1 * scale


def test_the_problem_takes_b_in_closed_form_and_a_by_finite_differences(touching):
    problem, ref, x0, block = touching
    u_ref = ref.ctrl[0, 3:][:, problem._ctrl_order]
    traj = problem.rollout(x0, lambda t, x: u_ref[t], 2)
    fd = PersonProblem(block, 0, ref, replace(problem.s, analytic_control_jacobian=False))
    for p in (problem, fd):
        p.set_window(3, {1: (ref.body_pos[1, 3:5], ref.body_quat[1, 3:5])})
    assert not fd.analytic_b
    A, B = problem.derivatives(traj)
    A_fd, B_fd = fd.derivatives(traj)
    np.testing.assert_array_equal(A, A_fd)  # A: the same finite difference
    np.testing.assert_allclose(B, B_fd, atol=1e-5 * np.abs(B_fd).max())


@pytest.mark.parametrize("why, change", [
    ("integrator RK4", lambda m: setattr(m.opt, "integrator", mujoco.mjtIntegrator.mjINT_RK4)),
    ("elliptic", lambda m: setattr(m.opt, "cone", mujoco.mjtCone.mjCONE_ELLIPTIC)),
    ("force limits", lambda m: m.actuator_forcelimited.__setitem__(0, 1)),
    ("friction loss", lambda m: m.dof_frictionloss.__setitem__(7, 0.5)),
])
def test_models_outside_the_derivation_are_named(touching, why, change):
    m = copy.deepcopy(touching[0].m)
    assert unsupported_reason(m) is None
    change(m)
    assert why.split()[0] in unsupported_reason(m)


def _random_expansion(rng, H, nx, nu):
    L = rng.normal(size=(H + 1, nx, nx))
    return CostExpansion(rng.normal(size=(H + 1, nx)), rng.normal(size=(H, nu)), L @ L.transpose(0, 2, 1) + np.eye(nx),
                         np.tile(2.0 * np.eye(nu), (H, 1, 1)), 0.1 * rng.normal(size=(H, nu, nx)))


def test_the_structured_backward_pass_is_the_plain_one_on_the_humanoid(touching):
    problem, ref, x0, block = touching
    u_ref = ref.ctrl[0, 3:][:, problem._ctrl_order]
    traj = problem.rollout(x0, lambda t, x: u_ref[t], 6)
    A, B = problem.derivatives(traj)
    h, rows = problem.position_step
    assert h == pytest.approx(problem.m.opt.timestep) and rows.tolist() == [3, 4, 5]  # the root's rotation
    expansion = problem.cost_expansion(traj)
    plain, d1, d2 = backward_pass(A, B, expansion, 1e-3)
    structured, s1, s2 = backward_pass(A, B, expansion, 1e-3, np.float64, StepStructure.of(A, B, h, rows))
    # equal to the finite differences' rounding: their position rows hold q' = q + h v' to ~1e-10, which the
    # structured recursion takes as exact
    np.testing.assert_allclose(structured.K, plain.K, atol=1e-5 * np.abs(plain.K).max())
    np.testing.assert_allclose(structured.k, plain.k, atol=1e-5 * np.abs(plain.k).max())
    assert s1 == pytest.approx(d1, rel=1e-5) and s2 == pytest.approx(d2, rel=1e-5)
    # the rotation rows are what the correction carries: declared additive, the recursion is wrong
    wrong, _, _ = backward_pass(A, B, expansion, 1e-3, np.float64, StepStructure.of(A, B, h, np.array([], int)))
    assert np.abs(wrong.K - plain.K).max() > 1e-3 * np.abs(plain.K).max()


def test_the_structured_backward_pass_on_a_random_mechanical_step_in_both_precisions():
    rng = np.random.default_rng(5)
    H, nv, nu, h = 7, 6, 4, 0.01
    Av, Bv = 0.3 * rng.normal(size=(H, nv, 2 * nv)), 0.5 * rng.normal(size=(H, nv, nu))
    Av[:, :, nv:] += np.eye(nv)
    A = np.concatenate([np.concatenate([np.eye(nv), np.zeros((nv, nv))], 1) + h * Av, Av], axis=1)
    B = np.concatenate([h * Bv, Bv], axis=1)
    rows = np.array([1, 4])
    A[:, rows] += 0.05 * rng.normal(size=(H, 2, 2 * nv))  # two non-additive position rows
    B[:, rows] += 0.05 * rng.normal(size=(H, 2, nu))
    expansion = _random_expansion(rng, H, 2 * nv, nu)
    structure = StepStructure.of(A, B, h, rows)
    for dtype, tol in ((np.float64, 1e-10), (np.float32, 1e-4)):
        plain, _, _ = backward_pass(A, B, expansion, 1e-2, dtype)
        structured, _, _ = backward_pass(A, B, expansion, 1e-2, dtype, structure)
        np.testing.assert_allclose(structured.K, plain.K, atol=tol * np.abs(plain.K).max())
        np.testing.assert_allclose(structured.k, plain.k, atol=tol * np.abs(plain.k).max())
