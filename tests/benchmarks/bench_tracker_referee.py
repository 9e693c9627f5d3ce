"""The tracker alone on a referee bout: the track stage fed the truth's boxes of everyone in view (the boxers, the
referee and the people outside the ropes), so that what it prints is the tracker's doing, not the detector's.

    .venv/bin/python tests/benchmarks/bench_tracker_referee.py [BOUT_DIR ...] [--no-gate] [--detector MODEL]
        [--below-canvas M]

With no bout given, one is synthesised (seed 4900, 6 s, 30 fps, 4 cameras, 640 x 480, a referee and three people
outside). A person is "detected" where his mask shows >= 600 px (a fifth of a boxer at the median), his box the
truth's visible box with 1.5 px of noise. Prints per camera: boxer and referee IDF1, role confusion (the share of a
boxer's frames given to another person's id, or the referee's to a boxer's), the ids the tracker gave and how many
people it kept from the ids for standing outside the ring; with ``--no-gate`` the same without the ring gate.
``--detector MODEL`` (a detector ``.onnx``, as ``tracking.detector.model``) runs that detector instead of the truth;
``--below-canvas M`` sets ``tracking.ring_gate.below_canvas_m`` (``none``: no canvas test).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from ringcap.detect import DetectorSettings, make_detector
from ringcap.io.calibration import read_calibration
from ringcap.io.ground_truth import IN_RING, KIND_KEYPOINTS2D, read_ground_truth
from ringcap.synth import SynthSettings, synthesize_bout
from ringcap.track import TrackStageSettings, track_camera, track_metrics
from ringcap.track.ring_gate import RingGateSettings, ring_gate
from ringcap.track.stage import gt_boxes
from ringcap.triangulate.ring import RoleSettings

DETECTED_MASK_PX = 600
BOX_NOISE_PX = 1.5


class TruthDetector:
    """The truth's boxes of one camera, frame after frame (the track stage calls it once per decoded frame)."""

    def __init__(self, keypoints2d: Path, camera: str, seed: int = 0) -> None:
        table = pq.read_table(keypoints2d)
        frames, _, boxes = gt_boxes(table, camera)  # rows of the camera, in the table's order
        of_camera = table.column("camera").to_numpy(zero_copy_only=False).astype(str) == camera
        area = table.column("mask_area_px").to_numpy()[of_camera]
        keep = (area >= DETECTED_MASK_PX) & np.isfinite(boxes).all(axis=1)
        self.frames, self.boxes = frames[keep], boxes[keep]
        self.next_frame = 0
        self.rng = np.random.default_rng(seed)

    def detect(self, frame_bgr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        boxes = self.boxes[self.frames == self.next_frame]
        self.next_frame += 1
        boxes = boxes + self.rng.normal(0.0, BOX_NOISE_PX, boxes.shape)
        return boxes, np.full(len(boxes), 0.9)


def run(bout: Path, gated: bool, model: str | None = None, below_canvas_m: float | None = 0.5) -> None:
    manifest_cameras = sorted(p.stem for p in (bout / "videos").glob("*.mp4"))
    rig = read_calibration(bout / "calibration.toml")
    truth_path = bout / "ground_truth" / "keypoints2d.parquet"
    truth = read_ground_truth(truth_path, KIND_KEYPOINTS2D, roles=IN_RING)
    n_in_ring = len(np.unique(truth.column("person").to_numpy()))
    settings = TrackStageSettings(ring_gate=RingGateSettings(enabled=gated, below_canvas_m=below_canvas_m))
    print(f"{bout.name}, ring gate {'on' if gated else 'off'} (canvas test {below_canvas_m} m), {n_in_ring} ids, "
          f"{model or 'the truth boxes'}")
    print("camera | boxer IDF1 | referee IDF1 | referee recall | role confusion | ids | kept out")
    for camera in manifest_cameras:
        gate = ring_gate(rig, camera, RoleSettings(), settings.ring_gate)
        tracks, info = track_camera(bout / "videos" / f"{camera}.mp4", camera, settings, n_persons=n_in_ring,
                                    ring=gate, detector=(make_detector(DetectorSettings(model=model)) if model
                                                         else TruthDetector(truth_path, camera)))
        m = track_metrics(tracks, truth, 30.0, info["n_frames"])
        role = m["per_role"]
        ref = role.get("referee", {})  # a bout without a referee prints NaN
        print(f"{camera} | {role['boxer']['idf1']:.3f} | {ref.get('idf1', float('nan')):.3f} | "
              f"{ref.get('recall', float('nan')):.3f} | {m['role_confusion_frac']:.3f} | {m['n_tracks']} | "
              f"{info['outside_ring_tracks']}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("bouts", nargs="*", type=Path)
    ap.add_argument("--no-gate", action="store_true", help="also run without the ring gate")
    ap.add_argument("--detector", help="a detector model instead of the truth's boxes")
    ap.add_argument("--below-canvas", default="0.5", help="tracking.ring_gate.below_canvas_m, m ('none': off)")
    args = ap.parse_args()
    below = None if args.below_canvas.lower() == "none" else float(args.below_canvas)
    with tempfile.TemporaryDirectory() as tmp:
        bouts = args.bouts
        if not bouts:
            bouts = [Path(tmp) / "r4900"]
            synthesize_bout(SynthSettings("r4900", seed=4900, seconds=6.0, n_cameras=4, width=640, height=480,
                                          referee=True, n_outside=3), bouts[0])
        for bout in bouts:
            run(bout, gated=True, model=args.detector, below_canvas_m=below)
            if args.no_gate:
                run(bout, gated=False, model=args.detector, below_canvas_m=below)


if __name__ == "__main__":
    main()
