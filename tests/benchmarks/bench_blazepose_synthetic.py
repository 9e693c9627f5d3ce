"""How BlazePose's settings were chosen without the test set: PCK@0.1 (of the true box's diagonal) of each landmark
model and number of landmark passes on the true boxes of synthetic bouts, and the crops per second.

    .venv/bin/python tests/benchmarks/bench_blazepose_synthetic.py [BOUT_DIR ...] [--every N]

With no bout given, a small one is synthesised (seed 1, 2 s, 10 fps, 4 cameras, 640 x 480). The README's figures:
``resources/synth/demo01 resources/synth/demo02 --every 3`` after ``make demo`` (the demo's bouts are validation
data for BlazePose: it was never trained on them). Persons whose mask covers >= 4000 px are scored, on their
visible keypoints. The real Pose2Sim videos are the test set and are measured once, by ``bench_real_2d.py``.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import yaml  # noqa: E402

from ringcap.models import resolve_model_path  # noqa: E402
from ringcap.pose2d.estimator import PoseEstimator, PoseSettings  # noqa: E402
from ringcap.settings import parse_settings  # noqa: E402
from ringcap.synth import SynthSettings, synthesize_bout  # noqa: E402
from ringcap.training.data import bout_frames  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
MIN_MASK_PX = 4000
VARIANTS = [("full", 1), ("full", 3), ("heavy", 1), ("heavy", 3)]


def score(bout: Path, estimators: dict, every: int) -> dict:
    hits: dict = {v: [] for v in estimators}
    seconds: dict = {v: 0.0 for v in estimators}
    crops = 0
    for _, frame, image, rows, idx in bout_frames(bout):
        if frame % every:
            continue
        keep = idx[(rows["area"][idx] >= MIN_MASK_PX) & np.isfinite(rows["box"][idx]).all(axis=1)]
        if not len(keep):
            continue
        boxes, truth, visible = rows["box"][keep], rows["xy"][keep], rows["visible"][keep]
        diagonal = np.linalg.norm(boxes[:, 2:] - boxes[:, :2], axis=1)
        crops += len(keep)
        for variant, estimator in estimators.items():
            start = time.perf_counter()
            xy, _ = estimator.estimate_boxes(image, boxes)
            seconds[variant] += time.perf_counter() - start
            hits[variant].append((np.linalg.norm(xy - truth, axis=-1) / diagonal[:, None] < 0.1)[visible])
    return {v: {"pck10": float(np.concatenate(h).mean()) if h else float("nan"),
                "crops_per_s": crops / seconds[v] if seconds[v] else float("nan")} for v, h in hits.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("bouts", nargs="*", type=Path)
    ap.add_argument("--every", type=int, default=2, help="score every n-th frame")
    args = ap.parse_args()
    base = yaml.safe_load((REPO / "config" / "models" / "blazepose.yaml").read_text(encoding="utf-8"))["pose2d"]
    estimators = {}
    for model, passes in VARIANTS:
        name = f"mediapipe/pose_landmark_{model}.tflite"
        resolve_model_path(name)  # a named error if setup did not install it
        estimators[(model, passes)] = PoseEstimator(parse_settings(
            PoseSettings, {**base, "model": name, "landmark_passes": passes, "threads": 1}, "pose2d"))
    with tempfile.TemporaryDirectory() as tmp:
        bouts = args.bouts
        if not bouts:
            bouts = [Path(tmp) / "val01"]
            synthesize_bout(SynthSettings(bout_id="val01", seed=1, seconds=2.0, fps=10.0), bouts[0])
        print(f"{'bout':24s} {'landmark model':>15s} {'passes':>7s} {'PCK@0.1':>8s} {'crops/s':>8s}")
        for bout in bouts:
            for (model, passes), m in score(bout, estimators, args.every).items():
                print(f"{bout.name:24s} {model:>15s} {passes:7d} {m['pck10']:8.3f} {m['crops_per_s']:8.1f}")


if __name__ == "__main__":
    main()
