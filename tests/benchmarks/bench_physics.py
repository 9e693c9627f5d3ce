"""Benchmark: mocap frames tracked per second for K = 2 on a synthetic bout, with the time split and the metrics.

    OMP_NUM_THREADS=1 .venv/bin/python tests/benchmarks/bench_physics.py [seconds] [seed] [perturb|fit|truth] [--baseline]

The "kinematic fit" is either (``perturb``, the default) the synthetic ground truth perturbed by
``ringcap.physics.perturb`` (jitter, person 1 pushed 8 cm into person 0, everyone sunk 2 cm into the floor), or
(``fit``) the real ``ringcap.fit.fit_bout`` on noisy synthetic 3D and 2D keypoints (bench_fit's inputs, 4 cameras;
adds the fit's own time, about 7 s per bout-second), or (``truth``) the truth itself: the residual force the
tracker needs to follow the synthetic (kinematic, not simulated) motion says how physical that motion is. The time
split is summed over the persons (their processes or threads).
``--baseline`` tracks the same input a second time with :data:`BASELINE` (the tracker's settings before #19's speed
work: a 0.25 s horizon, Jacobians every 8 knots from each window's start and at its end, none reused, B by finite
differences too, a double-precision backward pass, iterations every second frame, persons in threads) and prints
the frames/s ratio and the metrics side by side: on a shared machine only such same-run ratios compare. Code-level
changes (the backward pass's algebra, inverse and structure) stay in; against earlier
*code*, run this script of a ``git archive`` tree with ``PYTHONPATH=TREE/src`` in the same time window, several
seeds each, and compare the CPU seconds (the figure the other processes on a shared machine disturb least).
Tracking error against the truth swings by ~2 mm from rounding alone: compare medians over seeds.
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import json  # noqa: E402
import resource  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

from dataclasses import replace  # noqa: E402

import numpy as np  # noqa: E402

from ringcap.body import forward_numpy, load_body_model  # noqa: E402
from ringcap.physics import PhysicsSettings, SmplSequence, build_bout_model, perturb, physics_metrics, track_bout  # noqa
from ringcap.synth.bodies import make_boxers  # noqa: E402
from ringcap.synth.motion import generate_motion  # noqa: E402


def kinematic_fit(body, truth: SmplSequence, seconds: float, seed: int) -> SmplSequence:
    """The fit stage on bench_fit's noisy synthetic keypoints of the same bout (same seed -> same boxers)."""
    import torch
    from bench_fit import synthetic_inputs
    from ringcap.fit import FitSettings, fit_bout, load_priors

    torch.set_num_threads(1)
    _, joints, kp, assoc, rig, _ = synthetic_inputs(seconds, 4, 0.02, 3.0, seed=seed)
    fit = fit_bout(joints, kp, assoc, rig, body, load_priors(), FitSettings(), 30.0, bout="bench")
    return SmplSequence.from_table(fit.to_table())


BASELINE = {"derivative_reuse": False, "derivative_skip": 8, "derivative_window_ends": True, "backward_float32": False,
            "replan_every": 2, "horizon_s": 0.25, "analytic_control_jacobian": False, "parallel": "threads"}
COMPARED = ("mpjpe_mm", "kinematic_mpjpe_mm", "reference_mpjpe_mm", "mpjpe_ref_mm", "penetration_max_mm",
            "floor_penetration_max_mm", "falls", "lost_frames", "residual_force_pct_median", "residual_force_pct_max",
            "foot_skate_mm", "accel_error_mm_s2", "kinematic_accel_error_mm_s2", "jitter_mm_s3", "kinematic_jitter_mm_s3")


def cpu_seconds() -> float:
    """CPU seconds of this process and of its finished children (the tracker's person processes, joined when it
    returns)."""
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def track(body, fit: SmplSequence, gt_joints: np.ndarray, settings: PhysicsSettings
          ) -> tuple[float, float, dict, dict]:
    """Track ``fit`` -> (wall seconds, CPU seconds of this process and its person processes, time split, metrics).
    On a loaded machine the CPU seconds are the steadier figure (the wall time counts the waits for a core)."""
    model = build_bout_model(body, fit, settings)
    start, cpu = time.perf_counter(), cpu_seconds()
    result = track_bout(model, fit, 30.0, settings)
    elapsed, cpu = time.perf_counter() - start, cpu_seconds() - cpu
    return elapsed, cpu, result.timings_s, physics_metrics(result, model, fit, gt_joints)


def main(seconds: float = 2.0, seed: int = 0, source: str = "perturb", baseline: bool = False) -> None:
    body = load_body_model()
    shapes, _ = make_boxers(body, 2, np.random.default_rng(seed))
    motion = generate_motion(shapes, seconds, 30.0, seed)
    stack = lambda n: np.stack([getattr(b, n) for b in motion.boxers])  # noqa: E731
    truth = SmplSequence(np.arange(motion.n_frames), np.arange(2), np.stack([b.shape.betas for b in motion.boxers]),
                         stack("global_orient"), stack("body_pose"), stack("transl"))
    gt_joints = np.stack([forward_numpy(body, truth.betas[k], truth.global_orient[k], truth.body_pose[k],
                                        truth.transl[k])[1] for k in range(2)])
    if source == "truth":  # the truth itself: how much residual force the synthetic motion needs (its realism)
        fit = truth
    elif source == "perturb":
        fit = perturb(truth, np.random.default_rng(seed + 1))
    else:
        fit = kinematic_fit(body, truth, seconds, seed)
    settings = PhysicsSettings()
    elapsed, cpu, timings, metrics = track(body, fit, gt_joints, settings)
    print(f"K=2, {motion.n_frames} frames ({seconds} s at 30 fps, input: {source}), {elapsed:.1f} s: "
          f"{(motion.n_frames - 1) / elapsed:.2f} mocap frames/s, {elapsed / seconds:.1f} s per bout-second "
          f"({cpu:.1f} CPU s)")
    print("time split s:", json.dumps({k: round(v, 2) for k, v in timings.items()}))
    print(json.dumps({k: (round(v, 2) if isinstance(v, float) else v) for k, v in metrics.items()
                      if k != "timings_s"}, indent=1))
    if baseline:
        base = replace(settings, tracking=replace(settings.tracking, **BASELINE))
        base_elapsed, base_cpu, base_timings, base_metrics = track(body, fit, gt_joints, base)
        print(f"baseline {BASELINE}: {base_elapsed:.1f} s ({base_cpu:.1f} CPU s), "
              f"{(motion.n_frames - 1) / base_elapsed:.2f} mocap frames/s; speed-up {base_elapsed / elapsed:.2f}x "
              f"wall, {base_cpu / cpu:.2f}x CPU")
        print("baseline time split s:", json.dumps({k: round(v, 2) for k, v in base_timings.items()}))
        fmt = lambda v: f"{v:.2f}" if isinstance(v, float) else str(v)  # noqa: E731
        print(f"{'metric':28s} {'baseline':>10s} {'now':>10s}")
        for key in COMPARED:
            if key in metrics:
                print(f"{key:28s} {fmt(base_metrics[key]):>10s} {fmt(metrics[key]):>10s}")


if __name__ == "__main__":
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))  # bench_fit, for the ``fit`` input
    flags = [a for a in sys.argv[1:] if a.startswith("--")]
    if set(flags) - {"--baseline"}:
        sys.exit(f"unknown option(s) {sorted(set(flags) - {'--baseline'})}; usage: see the module docstring")
    args = [a for a in sys.argv[1:] if not a.startswith("--")][:3]
    main(*(float(a) if i == 0 else int(a) if i == 1 else a for i, a in enumerate(args)), baseline="--baseline" in flags)
