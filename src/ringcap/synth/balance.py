"""Weight shift: a synthetic boxer's pelvis moved horizontally so that his centre of pressure stays under his feet.

The director's motion is kinematic. Punches swing the arms with nothing in the body answering them, and the pelvis
follows the feet's midpoint. Measured on the physics humanoids (:mod:`ringcap.physics.feasibility`), demo01's truth
put its centre of pressure 151 / 120 mm outside the feet at the median frame, where the Pose2Sim man's fit reads
about 40 mm: no body could make that motion, and the physics stage needed 8.5 % of body weight of root residual to
follow even the exact truth.

The cart-table model (Kajita et al., ICRA 2003) links a horizontal shift ``d(t)`` of the centre of mass to the
shift it causes in the centre of pressure: ``dp = d - (z_c / g) d''``. Each pass measures how far the centre of
pressure lies outside the support (the convex hull of the feet's load-bearing corners), solves that linear ODE for
``d`` by least squares (small penalties on ``d`` and ``d''`` keep it bounded and smooth), and the motion is solved
again with the pelvis moved by the sum of the passes' shifts: the legs to the same planted feet, the arms to the
same targets. The arms and legs do not move with the pelvis one for one, so a few passes converge on it.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spl

from ringcap.physics.feasibility import (GRAVITY, body_weight_n, centre_of_pressure, contact_points, nearest_in_hull,
                                         smoothed_wrench)
from ringcap.physics.humanoid import HumanoidModel

PASSES = 3  # demo01 (seed 1, 8 s): median overhang 151 / 120 mm -> 54 / 28 -> 21 / 2 -> 5 / 0 mm
SHIFT_PENALTY = 0.05  # on |d|^2 against the squared centre-of-pressure error (m^2): keeps the shift bounded
ACCEL_PENALTY = 0.002  # on |d''|^2, s^4: a smooth shift, no jerk of the pelvis
MIN_LOAD_FRAC = 0.2  # below this fraction of body weight on the floor (a hop) the centre of pressure is not defined
BREAK_S = 1.0  # after a clinch the boxers push off each other this long: held up by the opponent, not balanced
CLINCH_FADE_S = 0.3  # the shift fades out into a clinch and back in after its break over about this long


def pressure_excess(model: HumanoidModel, qpos: np.ndarray, fps: float) -> tuple[np.ndarray, np.ndarray]:
    """Person 0 of ``model`` along ``qpos`` (T, 70) (floor z = 0) -> (T, 2) m from his centre of pressure to the
    nearest point of his support (0 inside, in flight or nearly so) and (T,) m the height of his COM."""
    wrench, com, corners = smoothed_wrench(model, 0, qpos, fps)
    weight = body_weight_n(model, 0)
    cop = centre_of_pressure(wrench, com)
    excess = np.zeros((len(qpos), 2))
    for t in range(len(qpos)):
        support = contact_points(corners[t])[:, :2]
        if len(support) and wrench[t, 2] > MIN_LOAD_FRAC * weight and np.isfinite(cop[t]).all():
            excess[t] = nearest_in_hull(cop[t], support) - cop[t]
    return excess, com[:, 2]


def weight_shift(excess: np.ndarray, com_height_m: np.ndarray, fps: float) -> np.ndarray:
    """The horizontal COM shift ``d`` (T, 2) m whose centre-of-pressure shift ``d - (z_c / g) d''`` best brings
    the centre of pressure by ``excess`` (T, 2) m, for COM heights (T,) m at ``fps`` Hz (least squares with
    :data:`SHIFT_PENALTY` and :data:`ACCEL_PENALTY`; one banded solve per axis)."""
    n = len(excess)
    if n < 3:
        return np.zeros_like(excess)
    second = sp.diags([np.ones(n - 2), -2.0 * np.ones(n - 2), np.ones(n - 2)], [0, 1, 2], shape=(n - 2, n)) * fps ** 2
    second = sp.vstack([sp.csr_matrix((1, n)), second, sp.csr_matrix((1, n))]).tocsr()  # d'' at frames 1..n-2
    cart = sp.identity(n) - sp.diags(com_height_m / -GRAVITY[2]) @ second
    normal = (cart.T @ cart + SHIFT_PENALTY * sp.identity(n) + ACCEL_PENALTY * (second.T @ second)).tocsc()
    return np.stack([spl.spsolve(normal, cart.T @ excess[:, i]) for i in range(2)], axis=-1)
