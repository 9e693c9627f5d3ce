"""ringcap.synth.balance: the centre of pressure, its nearest support point, the cart-table weight shift, and a
synthetic bout whose boxers keep their centre of pressure under their feet (on the physics humanoids)."""

from dataclasses import replace

import numpy as np
import pytest

from ringcap.body import load_body_model
from ringcap.physics import SmplSequence, build_humanoids
from ringcap.physics.feasibility import centre_of_pressure, cop_overhang_mm, nearest_in_hull
from ringcap.physics.reference import person_qpos
from ringcap.synth.balance import SHIFT_PENALTY, weight_shift
from ringcap.synth.bodies import make_boxers
from ringcap.synth.motion import generate_motion

SQUARE = np.array([[0.0, 0.0], [0.2, 0.0], [0.2, 0.1], [0.0, 0.1]])


def test_nearest_support_point_is_the_point_inside_and_the_edge_outside():
    assert np.allclose(nearest_in_hull(np.array([0.1, 0.05]), SQUARE), [0.1, 0.05])
    assert np.allclose(nearest_in_hull(np.array([0.5, 0.05]), SQUARE), [0.2, 0.05])
    assert np.allclose(nearest_in_hull(np.array([-0.1, -0.1]), SQUARE), [0.0, 0.0])
    line = np.array([[0.0, 0.0], [0.1, 0.0], [0.3, 0.0]])  # collinear: the segment they span
    assert np.allclose(nearest_in_hull(np.array([0.2, 0.4]), line), [0.2, 0.0])
    assert np.allclose(nearest_in_hull(np.array([0.5, 0.0]), line), [0.3, 0.0])


def test_centre_of_pressure_lies_under_a_resting_body_and_moves_with_the_moment():
    weight = 800.0
    com = np.array([[0.3, -0.2, 1.0]] * 2)
    rest = np.array([[0.0, 0.0, weight, 0.0, 0.0, 0.0], [0.0, 0.0, weight, 0.0, 0.1 * weight, 0.0]])
    cop = centre_of_pressure(rest, com)
    assert np.allclose(cop[0], [0.3, -0.2])
    assert np.allclose(cop[1], [0.2, -0.2])  # a pitching moment +My needs the pressure 0.1 m behind (-x)
    assert np.isnan(centre_of_pressure(np.array([[0.0, 0.0, -1.0, 0, 0, 0]]), com[:1])).all()  # pulled up


def test_weight_shift_answers_a_steady_excess_with_the_same_shift_and_a_moving_one_by_the_cart_table():
    fps, n = 30.0, 120
    height = np.full(n, 0.95)
    steady = np.tile([0.05, -0.02], (n, 1))
    d = weight_shift(steady, height, fps)
    assert np.allclose(d[40:80], steady[40:80] / (1.0 + SHIFT_PENALTY), rtol=0.02)
    t = np.arange(n) / fps
    moving = np.stack([0.05 * np.sin(2 * np.pi * 1.0 * t), np.zeros(n)], axis=-1)
    d = weight_shift(moving, height, fps)
    accel = np.gradient(np.gradient(d[:, 0], 1.0 / fps), 1.0 / fps)
    achieved = d[:, 0] - height / 9.81 * accel  # the pressure shift the COM shift makes
    inner = slice(15, n - 15)
    assert np.sqrt(np.mean((achieved[inner] - moving[inner, 0]) ** 2)) < 0.2 * np.sqrt(np.mean(moving[inner, 0] ** 2))
    assert np.abs(d).max() < 0.1  # bounded: a 5 cm excess at 1 Hz asks for a few cm, not metres


@pytest.fixture(scope="module")
def bout():
    body = load_body_model()
    shapes, _ = make_boxers(body, 2, np.random.default_rng(1))
    shifted = generate_motion(shapes, 4.0, 30.0, 1)
    kinematic = generate_motion(tuple(replace(s, humanoid=None) for s in shapes), 4.0, 30.0, 1)
    return shapes, shifted, kinematic


def _overhang_mm(shapes, motion) -> np.ndarray:
    """(K,) median centre-of-pressure overhang of each boxer's motion on his physics humanoid."""
    out = []
    for shape, boxer in zip(shapes, motion.boxers):
        seq = SmplSequence(np.arange(motion.n_frames), np.arange(1), shape.betas[None], boxer.global_orient[None],
                           boxer.body_pose[None], boxer.transl[None])
        model = build_humanoids([shape.humanoid])
        out.append(np.median(cop_overhang_mm(model, person_qpos(seq, 0, shape.humanoid)[None], 30.0)))
    return np.array(out)


def test_shifted_boxers_keep_their_centre_of_pressure_under_their_feet_on_the_same_footwork(bout):
    shapes, shifted, kinematic = bout
    before, after = _overhang_mm(shapes, kinematic), _overhang_mm(shapes, shifted)
    assert np.all(before > 60.0)  # the kinematic director's boxers lean on nothing
    assert np.all(after < 20.0)
    for a, b in zip(shifted.boxers, kinematic.boxers):
        assert np.array_equal(a.planted, b.planted)
        ankles = [7, 8]
        assert np.abs(a.joints[:, ankles] - b.joints[:, ankles]).max() < 0.01  # the same steps, the same feet
        shift = np.linalg.norm(a.joints[:, 0, :2] - b.joints[:, 0, :2], axis=1)
        assert 0.005 < np.median(shift) < 0.08  # a weight shift of centimetres, not a different bout
