"""The video 2D source on the real Pose2Sim videos (issue 18's must-show): per camera, the man's recall (a tracked
box at IoU >= 0.5 with the extent of his OpenPose keypoints of confidence > 0.3) and PCK@0.1 (his confident
keypoints within 0.1 x that extent's diagonal of the matched row's), for each model set given, in one run.

    .venv/bin/python tests/benchmarks/bench_real_2d.py [CONFIG.yaml ...] [--cameras cam01,cam02] [--frames N]

Each CONFIG is a model file of ``config/models/`` (its ``tracking`` and ``pose2d`` sections); ``demo`` (the
default first entry) is the shipped demo models trained on synthetic renders. The stages run in-process as the
workflow runs them (``track_camera`` with two ids, as the bout's sheet row asks, then ``pose_camera``). The
reference is the bout's OpenPose JSON; "the man" is, per frame, its largest person by keypoint extent that is not
the planted distractor (this dataset's README: confidence exactly 1.0 on each of its joints). The other reference
persons (the bystander in cam01 and cam02) are in ``all persons``. Prints a table and JSON; a measurement, not a
test (never tune on these videos: they are the test set).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import yaml  # noqa: E402

from ringcap.eval.tracking import box_iou  # noqa: E402
from ringcap.io.keypoint_json import read_openpose_dir  # noqa: E402
from ringcap.io.keypoints2d import Keypoints2D  # noqa: E402
from ringcap.pose2d import reference_metrics  # noqa: E402
from ringcap.pose2d.estimator import PoseSettings  # noqa: E402
from ringcap.pose2d.stage import pose_camera  # noqa: E402
from ringcap.settings import parse_settings  # noqa: E402
from ringcap.track import TrackStageSettings, track_camera  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tests"))  # support.pose2sim_main_person
from support import pose2sim_main_person  # noqa: E402
DATA = REPO.parent / "shared" / "realdata" / "pose2sim-demo-multiperson"
CAMERAS = ("cam01", "cam02", "cam03", "cam04")
N_IDS = 2  # the sheet's n_boxers for this bout (config/bouts-pose2sim-video.tsv)


def model_sections(config: str) -> tuple[dict, dict]:
    if config == "demo":
        return {}, {}
    data = yaml.safe_load(Path(config).read_text(encoding="utf-8"))
    return data.get("tracking", {}), data.get("pose2d", {})


def measure(config: str, cameras: tuple[str, ...], n_frames: int | None) -> dict:
    tracking, pose = model_sections(config)
    track_settings = parse_settings(TrackStageSettings, tracking, "tracking")
    pose_settings = parse_settings(PoseSettings, pose, "pose2d")
    out = {}
    for cam in cameras:
        video = DATA / "videos" / f"{cam}.mp4"
        start = time.perf_counter()
        tracks, info = track_camera(video, cam, track_settings, n_frames=n_frames, n_persons=N_IDS, fps=60.0)
        kp = pose_camera(video, tracks, pose_settings, n_frames=n_frames)
        seconds = time.perf_counter() - start
        reference = read_openpose_dir(DATA / "pose_openpose_body25" / f"{cam}_json", cam)
        if n_frames is not None:
            reference = reference.select(np.flatnonzero(reference.frame < n_frames))
        man = reference_metrics(kp, reference.select(pose2sim_main_person(reference)))
        everyone = reference_metrics(kp, reference)
        # the man's track ids: one id for him throughout means no switch
        ids = _ids_on(kp, reference.select(pose2sim_main_person(reference)))
        out[cam] = {"man_recall50": man["reference_recall50"], "man_pck10": man["reference_pck10"],
                    "man_frames": man["reference_persons"], "man_track_ids": ids,
                    "all_recall50": everyone["reference_recall50"], "all_pck10": everyone["reference_pck10"],
                    "detections": int(len(kp)), "frames": int(info["n_frames"]), "seconds": round(seconds, 1)}
    return out


def _ids_on(kp: Keypoints2D, man: Keypoints2D) -> dict[str, int]:
    """How many of the man's frames each track id covers (its box at IoU >= 0.5 with his keypoint extent)."""
    counts: dict[str, int] = {}
    for i in range(len(man)):
        conf = man.confidence[i] > 0.3
        xy = man.xy[i][conf]
        ref = np.concatenate([xy.min(0), xy.max(0)])
        rows = np.flatnonzero(kp.frame == man.frame[i])
        if not len(rows):
            continue
        iou = box_iou(kp.box[rows], ref)[:, 0]
        if iou.max() >= 0.5:
            tid = str(int(kp.track_id[rows[int(np.argmax(iou))]]))
            counts[tid] = counts.get(tid, 0) + 1
    return counts


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("configs", nargs="*", default=["demo", str(REPO / "config" / "models" / "blazepose.yaml")])
    ap.add_argument("--cameras", default=",".join(CAMERAS))
    ap.add_argument("--frames", type=int, default=None, help="only the first N frames of each video")
    args = ap.parse_args()
    if not DATA.is_dir():  # a clone without ../shared/realdata: nothing to measure (make bench goes on)
        print(f"bench_real_2d: skipped, the real data is absent: {DATA}")
        return
    cameras = tuple(args.cameras.split(","))
    results = {config: measure(config, cameras, args.frames) for config in args.configs}
    print(f"{'models':<22}{'camera':<8}{'man recall50':>14}{'man PCK@0.1':>13}{'all recall50':>14}"
          f"{'ids on him':>16}{'s':>7}")
    for config, per_camera in results.items():
        for cam, m in per_camera.items():
            print(f"{Path(config).stem:<22}{cam:<8}{m['man_recall50']:>14.2f}{m['man_pck10']:>13.2f}"
                  f"{m['all_recall50']:>14.2f}{json.dumps(m['man_track_ids']):>16}{m['seconds']:>7.1f}")
    print(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
