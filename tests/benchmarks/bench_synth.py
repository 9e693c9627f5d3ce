"""Benchmark of ringcap.synth (not a pytest test): render frames/s and synthesis seconds per bout-second.

Run: PYTHONPATH=src .venv/bin/python tests/benchmarks/bench_synth.py [seconds] [n_cameras] [width] [height]
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import torch  # noqa: E402

from ringcap.body import load_body_model  # noqa: E402
from ringcap.synth.bodies import make_boxers  # noqa: E402
from ringcap.synth.bout import SynthSettings, _global_rotations, synthesize_bout  # noqa: E402
from ringcap.synth.motion import generate_motion  # noqa: E402
from ringcap.synth.render import RingRenderer  # noqa: E402
from ringcap.synth.rig import ring_rig  # noqa: E402


def main() -> None:
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 2.0
    n_cams = int(sys.argv[2]) if len(sys.argv) > 2 else 4
    width, height = (int(sys.argv[3]), int(sys.argv[4])) if len(sys.argv) > 4 else (640, 480)
    torch.set_num_threads(1)
    body = load_body_model()
    shapes, looks = make_boxers(body, 2, np.random.default_rng(0))
    t0 = time.perf_counter()
    motion = generate_motion(shapes, 30.0, 30.0, 0)
    print(f"motion: {time.perf_counter() - t0:.2f} s for a 30 s bout at 30 fps (2 boxers)")
    rig = ring_rig(n_cams, width, height, 0)
    joints, rotations = _global_rotations(motion)
    with RingRenderer(rig, looks) as renderer:
        n = 30
        t0 = time.perf_counter()
        for f in range(n):
            renderer.set_pose(joints[:, f], rotations[:, f])
            for c in range(n_cams):
                renderer.render(c)
        dt = time.perf_counter() - t0
    print(f"render: {n * n_cams / dt:.1f} camera-frames/s at {width}x{height} (RGB + segmentation + depth + warp)")
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        synthesize_bout(SynthSettings("bench", 0, seconds, n_cameras=n_cams, width=width, height=height),
                        Path(tmp) / "bench", body=body)
        dt = time.perf_counter() - t0
    print(f"synthesize_bout: {dt:.1f} s for {seconds:g} s, {n_cams} cameras, {width}x{height}: "
          f"{dt / seconds:.1f} s per bout-second")


if __name__ == "__main__":
    main()
