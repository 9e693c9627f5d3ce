"""Small bouts the tests make themselves: a few frames, two cameras, low resolution."""

from __future__ import annotations

import csv
from pathlib import Path

import cv2
import numpy as np
import yaml

from ringcap.cameras import Camera, Rig
from ringcap.io.calibration import write_calibration

REPO = Path(__file__).resolve().parents[1]
SHEET_COLUMNS = ("bout_id", "source2d", "cameras", "videos", "calibration", "calibration_format", "fps",
                 "frame_offsets", "n_boxers", "camera_sets")


def looking_at(name: str, eye: np.ndarray, target: np.ndarray, size: tuple[int, int] = (160, 120),
               hfov_deg: float = 70.0, dist: tuple[float, ...] = (-0.05, 0.01, 0.0, 0.0, 0.0)) -> Camera:
    """A camera at ``eye`` (m) looking at ``target`` (m), Z up."""
    forward = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    R = np.stack([right, down, forward])
    f = size[0] / 2 / np.tan(np.radians(hfov_deg) / 2)
    K = np.array([[f, 0, (size[0] - 1) / 2], [0, f, (size[1] - 1) / 2], [0, 0, 1]])
    return Camera(name, K, np.array(dist), R, -R @ eye, size)


def tiny_rig(n_cameras: int = 2, size: tuple[int, int] = (160, 120)) -> Rig:
    cams = []
    for i in range(n_cameras):
        a = 2 * np.pi * i / n_cameras
        eye = np.array([5 * np.cos(a), 5 * np.sin(a), 2.5])
        cams.append(looking_at(f"cam{i + 1:02d}", eye, np.array([0.0, 0.0, 1.0]), size))
    return Rig(tuple(cams))


def write_video(path: Path, camera: Camera, n_frames: int, fps: float = 30.0) -> None:
    """Two coloured discs (the 'boxers') circling the ring centre, drawn where the camera sees them."""
    path.parent.mkdir(parents=True, exist_ok=True)
    w, h = camera.image_size
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
    for i in range(n_frames):
        image = np.full((h, w, 3), 60, np.uint8)
        a = 2 * np.pi * i / max(n_frames, 1)
        for k, colour in enumerate(((40, 40, 220), (220, 80, 40))):
            p = np.array([np.cos(a + k * np.pi), np.sin(a + k * np.pi), 1.0])
            u, v = camera.project(p)
            if np.isfinite(u):
                cv2.circle(image, (int(u), int(v)), 10, colour, -1)
        writer.write(image)
    writer.release()


def write_tiny_bout(root: Path, bout_id: str, n_frames: int = 20, rig: Rig | None = None,
                    frames_per_camera: dict[str, int] | None = None) -> dict[str, str]:
    """Write videos and a calibration for one bout under ``root/bout_id``; returns its sheet row (source2d
    ``none``: the discs are no persons a detector would find, so the bout is only ingested and gets a QA page)."""
    rig = rig or tiny_rig()
    bout_dir = root / bout_id
    for cam in rig:
        write_video(bout_dir / "videos" / f"{cam.name}.mp4", cam, (frames_per_camera or {}).get(cam.name, n_frames))
    write_calibration(rig, bout_dir / "calibration.toml", "toml")
    return {"bout_id": bout_id, "source2d": "none", "cameras": ",".join(rig.names),
            "videos": f"{bout_dir}/videos/{{camera}}.mp4", "calibration": f"{bout_dir}/calibration.toml",
            "calibration_format": "toml", "fps": "30", "frame_offsets": "", "n_boxers": "2", "camera_sets": ""}


def write_sheet(path: Path, rows: list[dict[str, str]]) -> None:
    columns = list(SHEET_COLUMNS) + sorted({k for r in rows for k in r} - set(SHEET_COLUMNS))
    with open(path, "w", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, columns, delimiter="\t", lineterminator="\n")
        writer.writeheader()
        for row in rows:
            writer.writerow({c: row.get(c, "") for c in columns})


def write_config(path: Path, sheet: Path, camera_sets: dict | None = None, **sections) -> None:
    # Physics (seconds per bout-second) runs only where a test asks for it: physics_camsets=["all"].
    config = {"bouts": str(sheet), "camera_sets": camera_sets or {"all": []}, "synthetic": {},
              "physics_camsets": [], **sections}
    path.write_text(yaml.safe_dump(config), encoding="utf-8")


def synthetic_bout_row(bout_dir: Path, bout_id: str, camera_sets: str = "") -> dict[str, str]:
    """The sheet row of a bout that ringcap.synth wrote into ``bout_dir`` (2D source: its ground truth + noise)."""
    import json

    manifest = json.loads((bout_dir / "bout.json").read_text())
    cameras = ",".join(c["name"] for c in manifest["cameras"])
    return {"bout_id": bout_id, "source2d": "ground_truth", "cameras": cameras,
            "videos": f"{bout_dir}/videos/{{camera}}.mp4", "calibration": f"{bout_dir}/calibration.toml",
            "calibration_format": "toml", "fps": str(manifest["fps"]), "frame_offsets": "", "n_boxers": "2",
            "ground_truth": f"{bout_dir}/ground_truth", "camera_sets": camera_sets,
            # The synthetic floor (z = 0) given: the ground stage cannot fit one to a test bout's few standing feet
            # (the estimate from the feet is tests/test_ground.py's, and the demo's).
            "floor": "z=0"}


def write_coco_keypoints_from_ground_truth(bout_dir: Path, out_dir: Path, hide: dict[str, set[int]] | None = None,
                                           frames: dict[str, range] | None = None) -> dict[str, Path]:
    """Per-camera COCO-17 keypoint result files made from a synthetic bout's true 2D keypoints (exact, conf 0.9).

    ``hide`` drops persons from cameras (camera -> person ids); ``frames`` keeps only those frames of a camera.
    """
    import json

    from ringcap.io.ground_truth import KIND_KEYPOINTS2D, fixed_list_to_numpy, read_ground_truth

    table = read_ground_truth(bout_dir / "ground_truth" / "keypoints2d.parquet", KIND_KEYPOINTS2D)
    cams = table["camera"].cast("string").to_numpy(zero_copy_only=False)
    xs, ys = fixed_list_to_numpy(table["x_px"], (17,)), fixed_list_to_numpy(table["y_px"], (17,))
    visible = fixed_list_to_numpy(table["visible"], (17,))
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {}
    for cam in sorted(set(cams)):
        records = []
        for i in np.nonzero(cams == cam)[0]:
            person, frame = int(table["person"][i].as_py()), int(table["bout_frame"][i].as_py())
            if person in (hide or {}).get(cam, set()) or (frames and cam in frames and frame not in frames[cam]):
                continue
            ok = np.isfinite(xs[i]) & visible[i]
            if ok.sum() < 5:
                continue
            kps = np.stack([np.where(ok, xs[i], 0), np.where(ok, ys[i], 0), np.where(ok, 0.9, 0.0)], -1)
            records.append({"image_id": frame, "frame": frame, "keypoints": kps.reshape(-1).round(3).tolist(),
                            "score": 0.9, "category_id": 1})
        paths[cam] = out_dir / f"{cam}.json"
        paths[cam].write_text(json.dumps(records))
    return paths


def two_boxer_sequence(body, seconds: float, seed: int, fps: float = 30.0):
    """A synthetic two-boxer bout's ground truth through its gt_smpl table -> SmplSequence (the physics tests'
    input)."""
    from ringcap.io import ground_truth as gt
    from ringcap.physics import SmplSequence
    from ringcap.synth.bodies import make_boxers
    from ringcap.synth.motion import generate_motion

    shapes, _ = make_boxers(body, 2, np.random.default_rng(seed))
    motion = generate_motion(shapes, seconds, fps, seed)
    T = motion.n_frames
    cat = lambda n: np.concatenate([getattr(b, n) for b in motion.boxers])  # noqa: E731
    table = gt.smpl_table(np.tile(np.arange(T), 2), np.repeat(np.arange(2), T), cat("global_orient"),
                          cat("body_pose"), cat("transl"), np.repeat(np.stack([b.shape.betas for b in motion.boxers]),
                                                                     T, 0), cat("action"), cat("planted"),
                          np.tile(motion.clinch, 2))
    return SmplSequence.from_table(table)


def pose2sim_main_person(reference) -> np.ndarray:  # noqa: ANN001 (ringcap.io.keypoints2d.Keypoints2D)
    """Row indices of the Pose2Sim bout's man in its OpenPose keypoints: per frame the largest person (keypoint
    extent) with at least 4 keypoints of confidence > 0.3 that is not the planted distractor (its realdata README:
    confidence exactly 1.0 on each of its joints)."""
    rows = []
    for f in np.unique(reference.frame):
        best, size = None, 0.0
        for i in np.flatnonzero(reference.frame == f):
            conf = reference.confidence[i] > 0.3
            if conf.sum() < 4 or np.all(reference.confidence[i][conf] == 1.0):
                continue
            xy = reference.xy[i][conf]
            if (d := float(np.hypot(*(xy.max(0) - xy.min(0))))) > size:
                best, size = i, d
        if best is not None:
            rows.append(best)
    return np.asarray(rows, dtype=np.int64)
