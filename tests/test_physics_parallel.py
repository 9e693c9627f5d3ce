"""The tracker's persons in forked processes: the same motion as in threads, and a worker's failure surfaces."""

from dataclasses import replace

import numpy as np
import pytest

from ringcap.body import load_body_model
from ringcap.errors import ConfigError, StageError
from ringcap.physics import PhysicsSettings, SmplSequence, TrackingSettings, build_bout_model, perturb, track_bout
from ringcap.physics.mpc import Tracker
from ringcap.synth.bodies import make_boxers
from ringcap.synth.motion import generate_motion


@pytest.fixture(scope="module")
def inputs():
    """Three perturbed synthetic persons over 0.3 s (the third a copy of the first, 1.5 m away): with two workers,
    one of them owns two persons."""
    body = load_body_model()
    shapes, _ = make_boxers(body, 2, np.random.default_rng(3))
    motion = generate_motion(shapes, 0.3, 30.0, 3)
    stack = lambda n: np.stack([getattr(b, n) for b in motion.boxers])  # noqa: E731
    truth = SmplSequence(np.arange(motion.n_frames), np.arange(2), np.stack([b.shape.betas for b in motion.boxers]),
                         stack("global_orient"), stack("body_pose"), stack("transl"))
    fit = perturb(truth, np.random.default_rng(4))
    third = fit.transl[:1] + np.array([0.0, 1.5, 0.0])
    fit = replace(fit, person_ids=np.arange(3), betas=np.concatenate([fit.betas, fit.betas[:1]]),
                  global_orient=np.concatenate([fit.global_orient, fit.global_orient[:1]]),
                  body_pose=np.concatenate([fit.body_pose, fit.body_pose[:1]]),
                  transl=np.concatenate([fit.transl, third]))
    return body, fit


def _settings(parallel: str) -> PhysicsSettings:
    return PhysicsSettings(tracking=TrackingSettings(horizon_s=0.1, first_iterations=2, parallel=parallel))


def test_processes_track_exactly_as_threads(inputs):
    body, fit = inputs
    runs = {}
    for parallel in ("threads", "processes"):
        settings = _settings(parallel)
        runs[parallel] = track_bout(build_bout_model(body, fit, settings), fit, 30.0, settings)
    threads, processes = runs["threads"], runs["processes"]
    assert threads.joints.shape == (3, fit.n_frames, 24, 3) and not threads.lost.any()
    np.testing.assert_array_equal(processes.qpos, threads.qpos)
    np.testing.assert_array_equal(processes.ctrl, threads.ctrl)
    assert processes.timings_s["backward_s"] > 0  # the workers' phase times reach the result


def test_a_failing_worker_names_itself_and_its_error(inputs, monkeypatch):
    body, fit = inputs

    def broken(self, k, *args):
        raise FloatingPointError(f"person {k}: NaN in the plan")
    monkeypatch.setattr(Tracker, "_plan_person", broken)  # the forked workers inherit it
    settings = _settings("processes")
    with pytest.raises(StageError, match=r"physics worker \d failed:(.|\n)*FloatingPointError: person \d: NaN"):
        track_bout(build_bout_model(body, fit, settings), fit, 30.0, settings)


def test_the_parallel_setting_is_checked():
    with pytest.raises(ConfigError, match="processes' or 'threads', got 'gpu'"):
        PhysicsSettings(tracking=TrackingSettings(parallel="gpu"))
