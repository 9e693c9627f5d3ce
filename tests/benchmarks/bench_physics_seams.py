"""Benchmark (issue 19 part 3): do physics segments join without a seam? Prints figures, asserts nothing.

    OMP_NUM_THREADS=1 .venv/bin/python tests/benchmarks/bench_physics_seams.py [seconds] [seed] [lengths] [overlap]

    e.g. ... bench_physics_seams.py 12 0 4,6 2

On one synthetic two-boxer bout (``seconds`` at 30 fps; the "fit" is the truth perturbed by
``ringcap.physics.perturb``, bench_physics's default input) the tracker runs once over the whole bout and once per
segmentation (``lengths`` s, comma-separated, each with ``overlap`` s of context at every seam), each segment from
the fit at its first context frame, joined by :func:`ringcap.physics.join.join_results`, as the workflow's
``physics_segment`` / ``physics`` rules do. Per frame it takes the mean SMPL-24 joint distance between two runs and
prints, for each pair, the median and the 95th percentile and the maximum over the frames within ``overlap`` of a
seam of either plan ("at seams") and over the others ("outside"), and each run's error against the truth. The
issue's bar for results that do not depend on the segmentation: two lengths within 2 mm outside the seams and 5 mm
at them. Two simulations of the same frames started from different states differ by their tracking errors, so
the whole-bout run against itself is the floor: its tracking error against the truth is printed beside.
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from ringcap.body import forward_numpy, load_body_model  # noqa: E402
from ringcap.physics import PhysicsSettings, SmplSequence, build_bout_model, perturb, track_bout  # noqa: E402
from ringcap.physics.join import join_results, slice_sequence  # noqa: E402
from ringcap.segments import SegmentSettings, plan_segments  # noqa: E402
from ringcap.synth.bodies import make_boxers  # noqa: E402
from ringcap.synth.motion import generate_motion  # noqa: E402

FPS = 30.0


def segmented(model, fit: SmplSequence, settings: PhysicsSettings, length_s: float, overlap_s: float):
    """Track ``fit`` in segments of ``length_s`` -> (joined PhysicsResult, seam frames (bout frame numbers))."""
    plan = plan_segments(int(fit.frames[0]), fit.n_frames, FPS, SegmentSettings(length_s, overlap_s))
    pieces = [track_bout(model, slice_sequence(fit, seg), FPS, settings, segment=True) for seg in plan.segments]
    return join_results(pieces, plan, model, fit, np.eye(4)), [seg.start for seg in plan.segments[1:]]


def summary(values: np.ndarray) -> dict[str, float]:
    if len(values) == 0:
        return {}
    return {"median_mm": round(float(np.median(values)), 2), "p95_mm": round(float(np.percentile(values, 95)), 2),
            "max_mm": round(float(values.max()), 2), "frames": int(len(values))}


def main(seconds: float = 12.0, seed: int = 0, lengths: tuple[float, ...] = (4.0, 6.0), overlap_s: float = 2.0) -> None:
    body = load_body_model()
    shapes, _ = make_boxers(body, 2, np.random.default_rng(seed))
    motion = generate_motion(shapes, seconds, FPS, seed)
    stack = lambda n: np.stack([getattr(b, n) for b in motion.boxers])  # noqa: E731
    truth = SmplSequence(np.arange(motion.n_frames), np.arange(2), np.stack([b.shape.betas for b in motion.boxers]),
                         stack("global_orient"), stack("body_pose"), stack("transl"))
    gt = np.stack([forward_numpy(body, truth.betas[k], truth.global_orient[k], truth.body_pose[k],
                                 truth.transl[k])[1] for k in range(2)])  # (K, T, 24, 3)
    fit = perturb(truth, np.random.default_rng(seed + 1))
    settings = PhysicsSettings()
    model = build_bout_model(body, fit, settings)
    runs, seams, seconds_taken = {}, {}, {}
    start = time.perf_counter()
    runs["whole"], seams["whole"] = track_bout(model, fit, FPS, settings), []
    seconds_taken["whole"] = time.perf_counter() - start
    for length in lengths:
        start = time.perf_counter()
        runs[f"{length:g}s"], seams[f"{length:g}s"] = segmented(model, fit, settings, length, overlap_s)
        seconds_taken[f"{length:g}s"] = time.perf_counter() - start
    overlap = round(overlap_s * FPS)
    frames = np.arange(fit.n_frames)
    report: dict = {"bout_s": seconds, "seed": seed, "overlap_s": overlap_s, "seams": seams,
                    "wall_s": {k: round(v, 1) for k, v in seconds_taken.items()}, "vs_truth_mm": {}, "pairs": {}}
    for name, result in runs.items():
        report["vs_truth_mm"][name] = round(float(np.linalg.norm(result.joints - gt, axis=-1).mean() * 1000), 2)
    names = list(runs)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            per_frame = np.linalg.norm(runs[a].joints - runs[b].joints, axis=-1).mean(axis=(0, 2)) * 1000  # (T,) mm
            near = np.zeros(fit.n_frames, bool)
            for s in seams[a] + seams[b]:
                near |= np.abs(frames - s) <= overlap
            report["pairs"][f"{a} vs {b}"] = {"at_seams": summary(per_frame[near]),
                                              "outside": summary(per_frame[~near])}
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    args = sys.argv[1:]
    main(float(args[0]) if args else 12.0, int(args[1]) if len(args) > 1 else 0,
         tuple(float(x) for x in args[2].split(",")) if len(args) > 2 else (4.0, 6.0),
         float(args[3]) if len(args) > 3 else 2.0)
