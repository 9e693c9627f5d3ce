"""People who come and go through the physics tracker (issue 15), at kernel level on synthetic ground truth: a boxer
out of view for a long stretch, a third person present for part of the bout, K = 6 and K = 1.

Fit-like sequences: the synthetic bout's true SMPL motion with the development perturbation (jitter, a 2 cm sink
into the floor), one table row per frame a person is present (as the fit writes it), read back by
``SmplSequence.from_table``. The workflow-level run of the same cases is ``tests/benchmarks/presence_physics.py``.
"""

import numpy as np
import pyarrow as pa
import pytest
from threadpoolctl import threadpool_limits

from ringcap.body import forward_numpy, load_body_model
from ringcap.eval import mpjpe_mm
from ringcap.physics import (PhysicsSettings, SmplSequence, TrackingSettings, build_bout_model, perturb,
                             physics_metrics, to_table, track_bout)
from ringcap.physics.metrics import kinematic_bodies
from ringcap.physics.mpc import PARK_M
from ringcap.synth.bodies import make_boxers
from ringcap.synth.motion import generate_motion

FPS = 30.0
# Short horizon, few iterations, one thread: the CI cost (the backward pass, (horizon, 138, 138) matrices per person
# and iteration, is most of it). The tracker's logic (parking, entering, masks) is the stage's.
FAST = PhysicsSettings(tracking=TrackingSettings(horizon_s=0.05, first_iterations=1, threads=1))
# Over a second, tracking needs a longer look-ahead (with 0.05 s the joints drift 0.3 m from the reference in 20
# frames; re-planning every 4th frame instead of every 2nd drifts 0.2 m); the stage's is 0.25 s.
STEADY = PhysicsSettings(tracking=TrackingSettings(horizon_s=0.1, first_iterations=2, threads=1))


@pytest.fixture(autouse=True, scope="module")
def one_blas_thread():
    """As the physics adapter pins it: BLAS threads on the tracker's small matrices oversubscribe the cores
    (measured here 1.5x slower with the default under load)."""
    with threadpool_limits(limits=1):
        yield


@pytest.fixture(scope="module")
def body():
    return load_body_model()


def _motion(body, n_boxers: int, seconds: float, seed: int) -> SmplSequence:
    """The true SMPL motion of a synthetic bout of ``n_boxers`` (1 or 2) boxers."""
    shapes, _ = make_boxers(body, n_boxers, np.random.default_rng(seed))
    motion = generate_motion(shapes, seconds, FPS, seed)
    T = motion.n_frames
    stack = lambda name: np.stack([getattr(b, name) for b in motion.boxers])  # noqa: E731
    return SmplSequence(np.arange(T), np.arange(n_boxers), np.stack([b.shape.betas for b in motion.boxers]),
                        stack("global_orient"), stack("body_pose").reshape(n_boxers, T, 23, 3), stack("transl"))


def _join(parts: list[tuple[SmplSequence, np.ndarray]], ids: list[int]) -> SmplSequence:
    """Persons of several sequences (same frames), each moved by a (3,) m offset -> one sequence with ``ids``."""
    cat = lambda name: np.concatenate([getattr(s, name) for s, _ in parts])  # noqa: E731
    transl = np.concatenate([s.transl + off for s, off in parts])
    return SmplSequence(parts[0][0].frames, np.array(ids), cat("betas"), cat("global_orient"), cat("body_pose"),
                        transl)


def _as_fit_table(seq: SmplSequence, present: np.ndarray) -> SmplSequence:
    """The fit's table of ``seq`` with rows only where ``present`` (K, T) -> SmplSequence.from_table."""
    rows = [{"frame": int(f), "person_id": int(seq.person_ids[k]), "betas": seq.betas[k].tolist(),
             "global_orient": seq.global_orient[k, t].tolist(), "body_pose": seq.body_pose[k, t].reshape(-1).tolist(),
             "transl": seq.transl[k, t].tolist()}
            for k in range(seq.n_persons) for t, f in enumerate(seq.frames) if present[k, t]]
    out = SmplSequence.from_table(pa.Table.from_pylist(rows))
    np.testing.assert_array_equal(out.present, present)
    return out


def _away(seq: SmplSequence, metres: float) -> np.ndarray:
    """(3,) m offset that puts a person ``metres`` beside the pair ``seq`` (across the line between them)."""
    axis = seq.transl[1, :, :2].mean(0) - seq.transl[0, :, :2].mean(0)
    side = np.array([-axis[1], axis[0]]) / np.linalg.norm(axis)
    return np.array([*(metres * side), 0.0])


def _check_entries(result, present: np.ndarray, entering_m: float = 0.03, anywhere_m: float = 0.1) -> None:
    """Mean joint distance to the tracked reference: within ``anywhere_m`` on every present frame, within
    ``entering_m`` over the first 3 frames after each entry (a person entering from the fit's pose does not
    explode)."""
    err = np.linalg.norm(result.joints - result.reference_joints, axis=-1).mean(axis=-1)  # (K, T) m
    assert err[present].max() < anywhere_m, err[present].max()
    enters = present & ~np.concatenate([np.ones((present.shape[0], 1), bool), present[:, :-1]], axis=1)
    assert enters[:, 1:].any()  # someone enters after the start
    for k, t in zip(*np.nonzero(enters)):
        window = err[k, t: t + 3][present[k, t: t + 3]]
        assert window.max() < entering_m, (k, t, window)


def test_a_boxer_out_of_view_and_a_third_person_for_part_of_the_bout(body):
    """A 30-frame bout: boxer 1 out of view for 21 frames in the middle (leaves and comes back), a third person (a
    boxer of another synthetic bout, 3 m beside the pair) enters at frame 7 and leaves after frame 24. No fall,
    no penetration, on the floor; metrics over present frames only (recomputed here by hand)."""
    T = 30
    pair = _motion(body, 2, T / FPS, 3)
    extra = _motion(body, 1, T / FPS, 11)
    centre = lambda s: s.transl[:, :, :2].mean(axis=(0, 1))  # noqa: E731
    offset = _away(pair, 3.0) + np.array([*(centre(pair) - centre(extra)), 0.0])
    truth = _join([(pair, np.zeros(3)), (extra, offset)], [0, 1, 5])
    present = np.ones((3, T), dtype=bool)
    present[1, 5:26] = False  # boxer 1 out of view for 21 frames (0.7 s)
    present[2, :7] = present[2, 25:] = False  # the third person walks through
    fit = _as_fit_table(perturb(truth, np.random.default_rng(0), push_m=0.0), present)
    model = build_bout_model(body, fit, STEADY)
    result = track_bout(model, fit, FPS, STEADY, bout="presence")
    assert np.all(np.isfinite(result.joints)) and not result.lost.any()
    np.testing.assert_array_equal(result.present, present)
    # absent: parked far away with its contacts off; present: in the ring
    assert np.abs(result.joints[present][..., :2]).max() < 10.0
    assert result.joints[~present][..., 0].min() > PARK_M - 10.0
    assert result.n_contacts[~present].max() == 0 and result.penetration_mm[~present].max() == 0.0
    _check_entries(result, present)

    table = to_table(result)
    assert table.num_rows == int(present.sum())
    metrics = physics_metrics(result, model, fit)
    assert metrics["falls"] == 0 and metrics["lost_frames"] == 0 and metrics["present_frames"] == present.sum()
    assert metrics["penetration_max_mm"] < 0.5 and metrics["floor_penetration_max_mm"] < 0.5
    assert metrics["kinematic_floor_penetration_max_mm"] > 10.0  # the fit was sunk: the floor term had work to do
    per = metrics["per_person"]
    assert [per[p]["present_frames"] for p in ("0", "1", "5")] == [30, 9, 18]
    kin_joints, _ = kinematic_bodies(model, fit)
    for k, pid in enumerate(("0", "1", "5")):
        here = present[k]
        assert per[pid]["falls"] == 0 and per[pid]["floor_penetration_max_mm"] < 0.5
        # over present frames only: the same figure by hand from those frames, unlike one over every frame
        by_hand = mpjpe_mm(result.joints[k, here], kin_joints[k, here])
        assert per[pid]["mpjpe_ref_mm"] == pytest.approx(by_hand, rel=1e-9)
        assert per[pid]["mpjpe_ref_mm"] < 60.0  # (38.8 / 26.1 / 32.4 mm measured; the stage's horizon: ~12)
        if not here.all():
            assert mpjpe_mm(result.joints[k], kin_joints[k]) > 100.0 * per[pid]["mpjpe_ref_mm"]
        weight = result.residual_force_n[k, here] / result.body_weight_n[k] * 100.0
        assert per[pid]["residual_force_pct_median"] == pytest.approx(float(np.median(weight)))
    # overall: the present person-frames of everyone
    everyone = mpjpe_mm(result.joints[present], kin_joints[present])
    assert metrics["mpjpe_ref_mm"] == pytest.approx(everyone, rel=1e-9)
    # against the truth (the fit's persons matched to it): the physics stays within a few mm of the fit's error
    with_truth = physics_metrics(result, model, fit, _truth_joints(body, truth))
    assert abs(with_truth["mpjpe_mm"] - with_truth["kinematic_mpjpe_mm"]) < 10.0
    print(f"presence: mpjpe_ref per person, mm "
          f"{ {p: round(v['mpjpe_ref_mm'], 1) for p, v in per.items()} }, overall gap "
          f"{with_truth['mpjpe_mm'] - with_truth['kinematic_mpjpe_mm']:+.1f} mm")


def _truth_joints(body, seq: SmplSequence) -> np.ndarray:
    """(K, T, 24, 3) m the SMPL-24 joints of ``seq``."""
    return np.stack([forward_numpy(body, seq.betas[k], seq.global_orient[k], seq.body_pose[k], seq.transl[k])[1]
                     for k in range(seq.n_persons)])


def test_six_people_coming_and_going(body):
    """K = 6: three copies of a two-boxer bout 4 m apart, four of them present only for stretches; the joint model
    compiles (nq = 70 K), and a few frames simulate without a fall, penetration or a sunk body."""
    T = 6
    pair = _motion(body, 2, T / FPS, 3)
    offsets = (np.zeros(3), np.array([4.0, 0.0, 0.0]), np.array([0.0, 4.0, 0.0]))
    seq = _join([(pair, off) for off in offsets], list(range(6)))
    present = np.ones((6, T), dtype=bool)
    present[2, :2] = False  # enters
    present[3, 4:] = False  # leaves
    present[4, 1:3] = False  # out and back
    present[5, :1] = present[5, 4:] = False  # passes through
    fit = _as_fit_table(perturb(seq, np.random.default_rng(1), push_m=0.0), present)
    model = build_bout_model(body, fit, FAST)
    assert model.model.nq == 70 * 6 and model.model.nv == 69 * 6 and model.model.nu == 69 * 6
    result = track_bout(model, fit, FPS, FAST, bout="six")
    assert np.all(np.isfinite(result.joints)) and not result.lost.any()
    _check_entries(result, present)
    metrics = physics_metrics(result, model, fit)
    assert metrics["falls"] == 0 and metrics["penetration_max_mm"] < 0.5
    assert metrics["floor_penetration_max_mm"] < 0.5
    assert [metrics["per_person"][str(k)]["present_frames"] for k in range(6)] == list(present.sum(axis=1))
    assert to_table(result).num_rows == int(present.sum())


def test_one_person(body):
    """K = 1: a single boxer (a one-boxer synthetic bout), a few frames: tracks on the floor, no fall."""
    T = 5
    fit = perturb(_motion(body, 1, T / FPS, 5), np.random.default_rng(2), push_m=0.0)
    model = build_bout_model(body, fit, FAST)
    assert model.model.nq == 70
    result = track_bout(model, fit, FPS, FAST, bout="one")
    metrics = physics_metrics(result, model, fit)
    assert metrics["falls"] == 0 and metrics["persons"] == 1 and metrics["present_frames"] == T
    assert metrics["floor_penetration_max_mm"] < 0.5 and metrics["penetration_max_mm"] < 0.5
    assert metrics["mpjpe_ref_mm"] < 40.0
    assert to_table(result).num_rows == T
