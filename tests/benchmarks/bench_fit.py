"""Benchmark of ringcap.fit.fit_bout: frames per second per person and peak memory on a long synthetic bout.

Input: two boxers of the synthetic repertoire (``generate_motion``), their true COCO17 joints with Gaussian noise
as the "triangulation" and their projections into a ring rig with pixel noise as the associated 2D keypoints.

    .venv/bin/python tests/benchmarks/bench_fit.py --seconds 60 --cameras 4   (the README's figure; default 4 s)

Prints wall-clock and CPU-time rates (the CPU time is what the fit costs on an idle core; the machine is shared),
peak resident memory (``resource.getrusage``, includes torch's allocations) and the tracemalloc peak of Python/numpy
allocations during the fit, and the fit's accuracy against the truth.
"""

from __future__ import annotations

import argparse
import resource
import time
import tracemalloc

import numpy as np
import torch

from ringcap.associate.result import Association
from ringcap.body import forward_numpy, load_body_model
from ringcap.eval import accel_error_mm_s2, mpjpe_mm
from ringcap.fit import FitSettings, fit_bout, load_priors
from ringcap.io.keypoints2d import Keypoints2D
from ringcap.synth.bodies import make_boxers
from ringcap.synth.motion import generate_motion
from ringcap.synth.rig import ring_rig
from ringcap.triangulate.stage import Joints3D, Source


def synthetic_inputs(seconds: float, n_cameras: int, noise_3d_m: float, noise_2d_px: float, seed: int):
    body = load_body_model()
    rng = np.random.default_rng(seed)
    shapes, _ = make_boxers(body, 2, rng)
    motion = generate_motion(shapes, seconds, 30.0, seed)
    truth = np.stack([forward_numpy(body, b.shape.betas, b.global_orient, b.body_pose, b.transl)[2]
                      for b in motion.boxers], axis=1)  # (T, P, 17, 3)
    t, p = truth.shape[:2]
    rig = ring_rig(n_cameras, 640, 480, seed, distortion=True)
    joints = Joints3D(np.arange(t), np.arange(p), rig.names, truth + rng.normal(0, noise_3d_m, truth.shape),
                      np.zeros((t, p, 17)), np.ones((t, p, 17, n_cameras), bool),
                      np.full((t, p, 17), Source.TRIANGULATED, np.int8))
    uv = rig.project(truth) + rng.normal(0, noise_2d_px, (n_cameras,) + truth.shape[:-1] + (2,))  # (C, T, P, 17, 2)
    frame = np.broadcast_to(np.arange(t)[None, :, None], uv.shape[:3]).reshape(-1)
    camera = np.broadcast_to(np.array(rig.names)[:, None, None], uv.shape[:3]).reshape(-1)
    person = np.broadcast_to(np.arange(p)[None, None], uv.shape[:3]).reshape(-1)
    kp = Keypoints2D(frame, camera, person, uv.reshape(-1, 17, 2), np.full((len(frame), 17), 0.9),
                     np.zeros((len(frame), 4)))
    order = np.lexsort((kp.camera, person, kp.frame))
    n = len(order)
    assoc = Association(kp.frame[order], person[order], kp.camera[order], order, person[order],
                        np.full(n, n_cameras), np.zeros(n), np.zeros(n))
    return body, joints, kp, assoc, rig, truth


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=4.0)  # the README's figure: --seconds 60
    parser.add_argument("--cameras", type=int, default=4)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--noise-3d-mm", type=float, default=20.0)
    parser.add_argument("--noise-2d-px", type=float, default=3.0)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    body, joints, kp, assoc, rig, truth = synthetic_inputs(args.seconds, args.cameras, args.noise_3d_mm / 1000,
                                                           args.noise_2d_px, seed=3)
    priors = load_priors()
    settings = FitSettings()
    rss_before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    tracemalloc.start()
    wall, cpu = time.perf_counter(), time.process_time()
    fit = fit_bout(joints, kp, assoc, rig, body, priors, settings, 30.0, bout="bench")
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    _, traced_peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    rss_peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t, p = truth.shape[:2]
    print(f"fit_bout: {t} frames x {p} persons ({args.seconds:g} s at 30 fps), {args.cameras} cameras, "
          f"{args.threads} torch thread(s), windows of {settings.chunk_frames} frames")
    print(f"  wall {wall:.1f} s -> {t * p / wall:.1f} frames/s per person (bout frames with all persons: "
          f"{t / wall:.1f} /s)")
    print(f"  cpu  {cpu:.1f} s -> {t * p / cpu:.1f} frames/s per person of CPU time")
    print(f"  peak RSS {rss_peak / 1024:.0f} MiB (before the fit {rss_before / 1024:.0f} MiB); "
          f"tracemalloc peak {traced_peak / 2**20:.1f} MiB")
    print(f"  noisy input mpjpe {mpjpe_mm(joints.points, truth):.1f} mm, accel {accel_error_mm_s2(joints.points, truth, 30.0):.0f} mm/s^2;"
          f" fit mpjpe {mpjpe_mm(fit.joints_coco17, truth):.1f} mm, accel "
          f"{accel_error_mm_s2(fit.joints_coco17, truth, 30.0):.0f} mm/s^2")


if __name__ == "__main__":
    main()
