"""ringcap.physics.feasibility: the wrench no floor contact can supply, on hand-made wrenches with known answers and
on a humanoid that stands, tips over its toes, and is simulated by MuJoCo itself."""

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ringcap.body import load_body_model
from ringcap.physics import build_humanoids, person_body
from ringcap.physics.feasibility import (GRAVITY, box_corners, contact_points, motion_wrench, nearest_in_hull,
                                         unsupported_series, unsupported_wrench)
from ringcap.physics.humanoid import EULER_ORDER, HumanoidSettings

MASS, G = 80.0, 9.81
SQUARE = np.array([[x, y, 0.0] for x in (-0.1, 0.1) for y in (-0.1, 0.1)])  # m, a 20 cm square of contacts


def _standing_wrench(accel=(0.0, 0.0, 0.0), moment=(0.0, 0.0, 0.0)) -> np.ndarray:
    return np.concatenate([MASS * (np.asarray(accel) - GRAVITY), moment])


def test_a_body_resting_over_its_feet_needs_nothing_but_the_floor():
    left = unsupported_wrench(_standing_wrench(), np.array([0.03, -0.02, 1.0]), SQUARE)
    assert np.linalg.norm(left[:3]) < 1e-6 * MASS * G
    assert np.linalg.norm(left[3:]) < 1e-3


@pytest.mark.parametrize("outside_m", [0.05, 0.2])
def test_a_centre_of_mass_beyond_the_feet_leaves_its_weight_times_the_overhang_unsupported(outside_m):
    com = np.array([0.1 + outside_m, 0.0, 1.0])  # past the square's +x edge
    left = unsupported_wrench(_standing_wrench(), com, SQUARE)
    assert np.linalg.norm(left[:3]) < 1e-3 * MASS * G  # the floor still carries the weight
    assert np.linalg.norm(left[3:]) == pytest.approx(MASS * G * outside_m, rel=0.01)


def test_friction_bounds_the_horizontal_force_and_flight_leaves_everything():
    push = _standing_wrench(accel=(1.5 * G, 0.0, 0.0))  # 1.5 g forward on mu = 1 feet
    left = unsupported_wrench(push, np.array([0.0, 0.0, 1.0]), SQUARE, mu=1.0)
    # the force's distance to the friction cone's edge |f_x| = f_z: (1.5 - 1) / sqrt(2) of the weight
    assert np.linalg.norm(left[:3]) == pytest.approx(0.5 / np.sqrt(2.0) * MASS * G, rel=0.01)
    hover = _standing_wrench()  # no contact, no fall: the weight is unsupported
    assert np.linalg.norm(unsupported_wrench(hover, np.zeros(3), np.zeros((0, 3)))[:3]) == pytest.approx(MASS * G)
    falling = _standing_wrench(accel=GRAVITY)  # free fall needs nothing
    assert np.linalg.norm(unsupported_wrench(falling, np.zeros(3), np.zeros((0, 3)))) < 1e-9


def test_only_corners_at_the_floor_bear_load():
    corners = box_corners(np.array([0.0, 0.0, 0.05]), np.eye(3), np.array([0.1, 0.05, 0.04]))
    assert corners.shape == (8, 3) and np.allclose(np.sort(corners[:, 2]), [0.01] * 4 + [0.09] * 4)
    down = contact_points(corners)
    assert len(down) == 4 and np.all(down[:, 2] == 0.0)
    tilted = box_corners(np.zeros(3), Rotation.from_euler("y", 30, degrees=True).as_matrix(), np.full(3, 0.05))
    assert np.allclose(tilted.mean(axis=0), 0.0) and np.ptp(tilted[:, 2]) > 0.1


@pytest.fixture(scope="module")
def standing():
    """One humanoid of the shipped body model and a standing qpos with its lowest foot corner on the floor."""
    body = load_body_model()
    model = build_humanoids([person_body(body, np.zeros(10))])
    qpos = np.zeros(70)
    qpos[3:7] = Rotation.from_euler("x", 90, degrees=True).as_quat(scalar_first=True)  # Y-up canonical -> Z up
    _, _, corners = motion_wrench(model, 0, qpos[None], 30.0)
    qpos[2] -= corners[..., 2].min()
    return model, qpos


def _tipped(qpos: np.ndarray, model, degrees: float) -> np.ndarray:
    """The standing pose rotated rigidly about its toes' front edge by ``degrees``."""
    _, com, corners = motion_wrench(model, 0, qpos[None], 30.0)
    low = corners[0].reshape(-1, 3)
    # the toes lie where the feet reach farthest from the centre of mass
    offsets = low[:, :2] - com[0, :2]
    axis_dir = offsets[np.argmax(np.linalg.norm(offsets, axis=1))]
    axis_dir /= np.linalg.norm(axis_dir)
    edge = low[np.argmax(low[:, :2] @ axis_dir)].copy()
    edge[2] = 0.0
    turn = Rotation.from_rotvec(np.radians(degrees) * np.cross([0.0, 0.0, 1.0], [*axis_dir, 0.0]))
    out = qpos.copy()
    out[:3] = edge + turn.apply(qpos[:3] - edge)
    out[3:7] = (turn * Rotation.from_quat(qpos[3:7], scalar_first=True)).as_quat(scalar_first=True)
    return out


def _distance_outside(point: np.ndarray, support: np.ndarray) -> float:
    """(2,) m from the convex hull of the (N, 2) m support points (0 inside; the hull projection is tested in
    test_synth_balance)."""
    return float(np.linalg.norm(point - nearest_in_hull(point, support)))


def test_a_standing_humanoid_is_feasible_and_one_tipped_over_its_toes_is_not(standing):
    model, qpos = standing
    still = unsupported_series(model, 0, np.repeat(qpos[None], 5, axis=0), 30.0)
    weight = model.model.body_subtreemass[model.index[0].body[0]] * G
    assert np.all(still[:, 0] < 0.5) and np.all(still[:, 1] < 1e-3 * weight)  # < 1 mm of overhang
    tipped = _tipped(qpos, model, 25.0)
    _, com, corners = motion_wrench(model, 0, tipped[None], 30.0)
    overhang = _distance_outside(com[0, :2], contact_points(corners[0])[:, :2])
    assert overhang > 0.05  # the centre of mass is well past the toes
    held = unsupported_series(model, 0, np.repeat(tipped[None], 5, axis=0), 30.0)
    assert np.median(held[:, 1]) == pytest.approx(weight * overhang, rel=0.05)


def test_an_arm_swing_mujoco_simulated_reads_feasible_where_the_same_swing_made_kinematically_does_not(standing):
    """Both arms swing forward and back (3 Hz, 1.3 rad at the shoulders). Made kinematically, the rest of the body
    stays still and the arms' angular momentum comes from nowhere: the measure reads a large moment. Simulated by
    MuJoCo (the servos driven through the same swing, no residual), the floor supplied whatever moved the body, so
    the measure reads (nearly) nothing: what is left is the finite differences' error at 30 fps."""
    model, qpos = standing
    m = build_humanoids([person_body(load_body_model(), np.zeros(10))], HumanoidSettings()).model
    d = mujoco.MjData(m)
    ix = model.index[0]
    n_frames, fps = 21, 30.0
    hinges = [7 + 3 * list(EULER_ORDER).index(j) for j in (16, 17)]  # the shoulders' first hinges
    swing = np.repeat(qpos[None], n_frames, axis=0)
    for h in hinges:
        swing[:, h] = 1.3 * np.sin(np.arange(n_frames) / fps * 2 * np.pi * 3.0)
    d.qpos[ix.qpos] = qpos
    steps = int(round(1.0 / fps / m.opt.timestep))
    simulated = []
    for t in range(n_frames):
        simulated.append(d.qpos[ix.qpos].copy())
        for i in range(steps):
            d.ctrl[ix.ctrl[:63]] = swing[min(t + 1, n_frames - 1), 7:]
            mujoco.mj_step(m, d)
    weight = m.body_subtreemass[ix.body[0]] * G
    kinematic = unsupported_series(model, 0, swing, fps)[2:-2, 1]
    physical = unsupported_series(model, 0, np.array(simulated), fps)[2:-2, 1]
    assert np.max(np.abs(np.array(simulated)[:, hinges[0]])) > 0.5  # the simulated arms did swing
    assert np.percentile(kinematic, 75) > 0.05 * weight  # 5 cm of overhang and more
    assert np.percentile(physical, 75) < 0.2 * np.percentile(kinematic, 75)
