"""Throughput of the top-down 2D pose stage: crops/s of the demo model and of ViTPose-B (random weights), and the
stage's end-to-end throughput over bare ``InferenceSession.run`` on the same batches (prints figures).

Run: ``.venv/bin/python tests/benchmarks/bench_pose2d.py [BOUT_DIR] [--threads 2] [--frames 60] [--batch 16]``
where BOUT_DIR is a synthetic bout (``ringcap.synth`` output; its truth boxes stand in for the tracker's); without
one, resources/synth/demo01 if ``make demo`` made it, else 2 s synthesised with demo01's settings. The README's
figures are of ``resources/synth/demo01 --frames 240 --repeats 7``.

Per model, the same crops in the same batches of ``--batch``:
- bare: ``session.run`` on pre-normalised (B, 3, 256, 192) float32 blobs only;
- stage, sequential: :meth:`PoseEstimator.blob_of` (affine crops normalised in place) + :meth:`PoseEstimator.infer`
  (run, DARK decoding, mapping to frame px) from decoded frames held in memory, one after the other;
- stage, as it runs (demo model only): :func:`ringcap.pose2d.pose_frames` on the same frames held in memory, as the
  stage runs it (crops written into one batch buffer, model inline), and with ``overlap=True`` (the model in a
  worker thread while the next batch is cropped);
- stage + video (demo model only): :func:`ringcap.pose2d.pose_camera` on the camera's mp4, decoding included, over
  the bare time.
Each stage timing is paired with a bare run just before it; the figures are medians over ``--repeats`` pairs (the
ratio the median of the paired ratios), after a warm-up of each. The stage reuses one open session, as it does over
a camera's thousands of crops.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path
from typing import Callable

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402
import torch  # noqa: E402

from ringcap.io.ground_truth import KIND_KEYPOINTS2D, read_ground_truth  # noqa: E402
from ringcap.io.video import iter_frames  # noqa: E402
from ringcap.training.nets import ViTPose, export_onnx  # noqa: E402
from ringcap.pose2d import PoseEstimator, PoseSettings, pose_camera, pose_frames  # noqa: E402
from ringcap.track import Tracks  # noqa: E402
from ringcap.track.stage import gt_boxes  # noqa: E402
from small_bout import bout_dir  # noqa: E402


def timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def paired(bare, stage, repeats: int) -> tuple[float, float, float]:
    """Median bare time, median stage time and median of the paired ratios bare/stage, s: each stage run is timed
    right after a bare run (after one warm-up of each), so the ratio does not drift with the machine's load."""
    bare(), stage()
    pairs = np.array([(timed(bare), timed(stage)) for _ in range(repeats)])
    return float(np.median(pairs[:, 0])), float(np.median(pairs[:, 1])), float(np.median(pairs[:, 0] / pairs[:, 1]))


def load(bout: Path, camera: str, n_frames: int) -> tuple[list[np.ndarray], list[np.ndarray], Tracks]:
    gt = read_ground_truth(bout / "ground_truth" / "keypoints2d.parquet", KIND_KEYPOINTS2D)
    f, p, b = gt_boxes(gt, camera)
    ok = np.isfinite(b).all(axis=1) & (f < n_frames)
    tracks = Tracks(camera, f[ok], f[ok], p[ok], b[ok].astype(np.float32), np.ones(ok.sum(), np.float32))
    frames, boxes = [], []
    for index, image in iter_frames(bout / "videos" / f"{camera}.mp4", camera, frames=set(range(n_frames))):
        frames.append(image)
        boxes.append(tracks.box[tracks.frame == index])
    return frames, boxes, tracks


def bench_model(name: str, settings: PoseSettings, frames, boxes, batch: int, repeats: int
                ) -> tuple[PoseEstimator, Callable[[], None]]:
    """Prints bare and sequential-stage crops/s of one model -> (the estimator, the bare run on the same batches)."""
    est = PoseEstimator(settings)
    blob = np.concatenate([est.blob_of(img, b)[0] for img, b in zip(frames, boxes)])
    n = len(blob)
    per_frame = max(1, batch // max(1, int(np.mean([len(b) for b in boxes]))))

    def bare() -> None:
        for i in range(0, n, batch):
            est.session.run(None, {est.input_name: blob[i:i + batch]})

    def stage() -> None:
        for i in range(0, len(frames), per_frame):
            parts = [est.blob_of(img, b) for img, b in zip(frames[i:i + per_frame], boxes[i:i + per_frame])]
            est.infer(*(np.concatenate(x) for x in zip(*parts)))

    t_bare, t_stage, ratio = paired(bare, stage, repeats)
    print(f"{name:28s} {n:5d} crops  bare run {n / t_bare:8.1f} crops/s  stage {n / t_stage:8.1f} crops/s  "
          f"stage/bare {ratio:.3f} (sequential)")
    return est, bare


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("bout", type=Path, nargs="?", default=None)
    parser.add_argument("--camera", default="cam01")
    parser.add_argument("--frames", type=int, default=60)
    parser.add_argument("--batch", type=int, default=16)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--skip-vitpose", action="store_true")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    with bout_dir(args.bout, seconds=2.0) as bout:
        run(args, bout)


def run(args: argparse.Namespace, bout: Path) -> None:
    frames, boxes, tracks = load(bout, args.camera, args.frames)
    print(f"{len(frames)} frames of {bout.name}/{args.camera}, batch {args.batch}, {args.threads} threads, "
          f"CPU ({os.cpu_count()} cores visible)")
    demo = PoseSettings(threads=args.threads, batch_size=args.batch)
    est, bare = bench_model("demo (ringcap_pose.onnx)", demo, frames, boxes, args.batch, args.repeats)
    in_memory = list(enumerate(frames))
    for overlap, how in ((False, "as the stage runs: crops into one batch buffer, model inline"),
                         (True, "overlap=True: model in a worker thread while the next batch is cropped")):
        # One open session, as the stage has over a camera's thousands of crops.
        _, t_stage, ratio = paired(bare, lambda: pose_frames(in_memory, tracks, demo, overlap=overlap, estimator=est),
                                   args.repeats)
        print(f"{'demo, pose_frames (memory)':28s} {len(tracks):5d} crops  stage    {len(tracks) / t_stage:8.1f} "
              f"crops/s  stage/bare {ratio:.3f} ({how})")
    video = bout / "videos" / f"{args.camera}.mp4"
    _, t_video, ratio = paired(bare, lambda: pose_camera(video, tracks, demo, n_frames=len(frames), estimator=est),
                               args.repeats)
    print(f"{'demo, pose_camera + video':28s} {len(tracks):5d} crops  end to end {len(tracks) / t_video:8.1f} crops/s"
          f"  end-to-end/bare {ratio:.3f} (decoding included)")
    if not args.skip_vitpose:
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "vitpose_b_random.onnx"
            torch.manual_seed(0)
            export_onnx(ViTPose(), torch.zeros(1, 3, 256, 192), path, "heatmaps")
            vit_frames = frames[:6]  # 12 crops: ViTPose-B takes ~0.3-0.5 s per crop here
            bench_model("ViTPose-B (random weights)", PoseSettings(model=str(path), threads=args.threads,
                                                                   batch_size=args.batch),
                        vit_frames, boxes[: len(vit_frames)], args.batch, min(3, args.repeats))


if __name__ == "__main__":
    main()
