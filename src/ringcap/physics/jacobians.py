"""The control Jacobian B of one MuJoCo step in closed form, for the models the humanoid generator builds.

``mjd_transitionFD`` finds B by stepping once per control (69 steps of ~65 us each for a humanoid: a third of a
transition derivative). The controls enter the dynamics linearly, so B follows from quantities one forward pass
already holds:

- each actuator adds ``gain * ctrl`` along its transmission: ``dqfrc / dctrl = moment^T diag(gain)`` (nv, nu);
- the constraint solver (soft constraints, Newton or CG at convergence) finds ``a = argmin 1/2 (a - a0)^T M (a - a0)
  + sum_active 1/2 D_i (J_i a - aref_i)^2`` with ``a0 = M^-1 qfrc_smooth``; its active rows (``J a < aref``, the
  quadratic zone of frictionless and pyramidal contacts and limits; equalities always) give
  ``da / dqfrc = (M + J^T D J)^-1``;
- the ``implicitfast`` integrator then solves ``(M - dt qDeriv) qacc = M a`` with qDeriv the actuators' and joints'
  velocity damping, and steps ``v' = v + dt qacc``, ``q' = q + dt v'``.

So ``dv'/dctrl = dt (M - dt qDeriv)^-1 M (M + J^T D J)^-1 moment^T diag(gain)`` and ``dq'/dctrl = dt dv'/dctrl``
(tangent coordinates, as ``mjd_transitionFD``), except for free and ball joints' rotations, which integrate a
quaternion (``mjd_quatIntegrate`` at the new angular velocity). It matches the centred finite difference to about
1e-6 relative, in contact too (``tests/test_physics_derivatives.py``), in 0.4 ms against the 4.5 ms of the
controls' part of ``mjd_transitionFD`` on the humanoid. :func:`unsupported_reason` says when a model has a part
this does not cover (the caller then keeps the finite difference).
"""

from __future__ import annotations

import mujoco
import numpy as np
import scipy.linalg

_PYRAMIDAL = int(mujoco.mjtCone.mjCONE_PYRAMIDAL)
_EQUALITY = int(mujoco.mjtConstraint.mjCNSTR_EQUALITY)


def unsupported_reason(m: mujoco.MjModel) -> str | None:
    """Why :func:`control_jacobian` does not hold for model ``m`` (None: it does)."""
    if m.opt.integrator != mujoco.mjtIntegrator.mjINT_IMPLICITFAST:
        return f"integrator {mujoco.mjtIntegrator(m.opt.integrator).name} (only implicitfast is derived)"
    if m.opt.cone != _PYRAMIDAL:
        return "elliptic friction cones"
    if m.opt.noslip_iterations > 0:
        return "the noslip solver"
    if m.nu == 0 or m.na > 0 or np.any(m.actuator_dyntype != mujoco.mjtDyn.mjDYN_NONE):
        return "actuator dynamics (activations)"
    if np.any(m.actuator_gaintype != mujoco.mjtGain.mjGAIN_FIXED):
        return "a gain that is not fixed"
    if np.any(m.actuator_forcelimited):
        return "actuator force limits"
    if np.any(m.actuator_biastype == mujoco.mjtBias.mjBIAS_USER):
        return "a user actuator bias"
    if np.any(m.dof_frictionloss > 0) or (m.ntendon and np.any(m.tendon_frictionloss > 0)):
        return "friction loss (its constraints have linear zones)"
    if m.ntendon and np.any(m.tendon_damping > 0):
        return "tendon damping"
    return None


def _dense_rows(values: np.ndarray, rownnz: np.ndarray, rowadr: np.ndarray, colind: np.ndarray, n_rows: int,
                n_cols: int) -> np.ndarray:
    out = np.zeros((n_rows, n_cols))
    if n_rows:
        mujoco.mju_sparse2dense(out, values, rownnz[:n_rows], rowadr[:n_rows], colind)
    return out


def control_jacobian(m: mujoco.MjModel, d: mujoco.MjData, out: np.ndarray | None = None,
                     rotations: list[np.ndarray] | None = None) -> np.ndarray:
    """B (2 nv, nu) of one ``mj_step`` from the state in ``d``, which must have been through ``mj_forward`` at its
    qpos, qvel, ctrl (and mocap poses). Rows: tangent positions, then velocities, as ``mjd_transitionFD``.
    ``rotations``: :func:`rotation_dofs` of ``m``, when the caller keeps them (they cost a loop over the joints)."""
    nv, nu, nefc = m.nv, m.nu, d.nefc
    dt = m.opt.timestep
    M = np.zeros((nv, nv))
    mujoco.mj_fullM(m, d, M)
    moment = _dense_rows(d.actuator_moment, d.moment_rownnz, d.moment_rowadr, d.moment_colind, nu, nv)
    forcing = moment.T * m.actuator_gainprm[:, 0]  # (nv, nu) dqfrc / dctrl
    # implicitfast's qDeriv: the actuators' velocity bias (-kv for position servos) and the joints' damping
    q_deriv = (moment.T * m.actuator_biasprm[:, 2]) @ moment - np.diag(m.dof_damping)
    hessian = M.copy()
    if nefc:
        if mujoco.mj_isSparse(m):
            J = _dense_rows(d.efc_J, d.efc_J_rownnz, d.efc_J_rowadr, d.efc_J_colind, nefc, nv)
        else:
            J = d.efc_J[: nefc * nv].reshape(nefc, nv)
        # the active set from the solution itself (efc_state is the last line search's, which can lag it);
        # equality rows are two-sided, always in their quadratic zone
        active = (J @ d.qacc < d.efc_aref[:nefc]) | (d.efc_type[:nefc] == _EQUALITY)
        Ja = J[active]
        hessian += (Ja.T * d.efc_D[:nefc][active]) @ Ja
    da = scipy.linalg.cho_solve(scipy.linalg.cho_factor(hessian), forcing)
    implicit = scipy.linalg.lu_factor(M - dt * q_deriv)
    dv = dt * scipy.linalg.lu_solve(implicit, M @ da)
    out = np.empty((2 * nv, nu)) if out is None else out
    out[:nv], out[nv:] = dt * dv, dv
    rotations = rotation_dofs(m) if rotations is None else rotations
    if len(rotations):
        # a quaternion integrates by exp(dt w'): its tangent moves by mjd_quatIntegrate's Dvel (dw'), not dt dw'
        v_next = d.qvel + dt * scipy.linalg.lu_solve(implicit, M @ d.qacc)
        d_vel, d_quat, d_scale = np.zeros(9), np.zeros(9), np.zeros(3)
        for dofs in rotations:
            mujoco.mjd_quatIntegrate(v_next[dofs], dt, d_quat, d_vel, d_scale)
            out[dofs] = dt * d_vel.reshape(3, 3) @ dv[dofs]  # Dvel is per unit of vel * scale
    return out


def rotation_dofs(m: mujoco.MjModel) -> list[np.ndarray]:
    """The (3,) angular dofs of each free and ball joint: their positions are quaternions."""
    out = []
    for j in range(m.njnt):
        adr = int(m.jnt_dofadr[j])
        if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
            out.append(np.arange(adr + 3, adr + 6))
        elif m.jnt_type[j] == mujoco.mjtJoint.mjJNT_BALL:
            out.append(np.arange(adr, adr + 3))
    return out
