"""Association + triangulation on a synthetic demo bout, scored against its ground truth (prints figures).

Run: ``.venv/bin/python tests/benchmarks/bench_reconstruct.py [--bout demo01] [--camset all|pair_front|cam01,cam02]
[--frames N] [--verbose]``. Single-threaded BLAS. ``--bout`` is a demo bout under resources/synth/ (``make demo``
writes them) or a bout directory; when there is none, 3 s are synthesised with demo01's settings.

The per-camera detections are built exactly as the workflow's ``keypoints_from_ground_truth`` rule does: the true
2D keypoints of ``resources/synth/{bout}/ground_truth/keypoints2d.parquet`` through the noise model with default
:class:`NoiseSettings` and seed ``stable_seed(bout, camera)``; per-view track ids are the true ids shuffled per
camera. ``n_persons`` comes from the bout's number of boxers, as the workflow's ``association_settings`` does.

Printed: :func:`triangulation_metrics`, frames/s of ``associate`` and ``triangulate_bout``, and diagnostics:
association row accuracy (rows given the person that the per-view truth says), frames where a person's
association disagrees with the truth (id flips), person-frames without a 3D estimate and why (no detection, 2D
only, triangulated but rejected), and the sources (triangulated / spline / EKF) of the joints.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

import small_bout  # noqa: E402
from ringcap.associate import Association, AssociationSettings, associate  # noqa: E402
from ringcap.io.calibration import read_calibration  # noqa: E402
from ringcap.io.ground_truth import KIND_KEYPOINTS2D, read_ground_truth  # noqa: E402
from ringcap.io.keypoints2d import Keypoints2D  # noqa: E402
from ringcap.source2d import noisy_keypoints_from_ground_truth, stable_seed  # noqa: E402
from ringcap.triangulate.metrics import read_ground_truth_joints, triangulation_metrics  # noqa: E402
from ringcap.triangulate.noise import NoiseSettings  # noqa: E402
from ringcap.triangulate.stage import Joints3D, Source, TriangulationSettings, triangulate_bout  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
CAMERA_SETS = {"all": [], "pair_front": ["cam01", "cam02"]}


def build_keypoints(bout_dir: Path, bout: str, cameras: list[str]) -> Keypoints2D:
    table = read_ground_truth(bout_dir / "ground_truth" / "keypoints2d.parquet", KIND_KEYPOINTS2D)
    return Keypoints2D.concat(noisy_keypoints_from_ground_truth(table, c, NoiseSettings(), stable_seed(bout, c))
                              for c in cameras)


def true_person_of_rows(kp: Keypoints2D, bout_dir: Path) -> np.ndarray:
    """(N,) the true person of every detection row, recovered from the per-camera shuffle of track ids (the ids
    are a permutation of the true ids per camera: matched by 2D distance to the true keypoints)."""
    table = read_ground_truth(bout_dir / "ground_truth" / "keypoints2d.parquet", KIND_KEYPOINTS2D)
    cam = table["camera"].cast("string").to_numpy(zero_copy_only=False)
    frame = table["bout_frame"].to_numpy()
    person = table["person"].to_numpy().astype(int)
    x = np.stack(table["x_px"].to_numpy(zero_copy_only=False))
    y = np.stack(table["y_px"].to_numpy(zero_copy_only=False))
    gt_xy = np.stack([x, y], axis=-1)
    index = {(c, int(f), int(p)): i for i, (c, f, p) in enumerate(zip(cam, frame, person))}
    out = np.full(len(kp), -1)
    persons = np.unique(person)
    for c in kp.cameras:
        for tid in np.unique(kp.track_id[kp.camera == c]):
            rows = np.flatnonzero((kp.camera == c) & (kp.track_id == tid))
            cost = []
            for p in persons:
                d = [np.nanmedian(np.linalg.norm(kp.xy[r] - gt_xy[index[(c, int(kp.frame[r]), int(p))]], axis=-1))
                     for r in rows[:50] if (c, int(kp.frame[r]), int(p)) in index]
                cost.append(np.nanmedian(d) if d else np.inf)
            out[rows] = persons[int(np.argmin(cost))]
    return out


def association_diagnostics(assoc: Association, truth_of_row: np.ndarray, kp: Keypoints2D, verbose: bool) -> None:
    truth = truth_of_row[assoc.row]
    persons = np.unique(assoc.person_id)
    mapping = {}
    for p in persons:
        vals, counts = np.unique(truth[assoc.person_id == p], return_counts=True)
        mapping[int(p)] = int(vals[np.argmax(counts)])
    mapped = np.array([mapping[int(p)] for p in assoc.person_id])
    wrong = mapped != truth
    print(f"association: {len(assoc)} rows of {len(kp)} detections; person -> truth {mapping}; "
          f"rows with the wrong person {wrong.sum()} ({wrong.mean():.3%}); "
          f"rows by n_views {dict(zip(*[a.tolist() for a in np.unique(assoc.n_views, return_counts=True)]))}")
    frames = np.unique(kp.frame)
    multi = np.array([len(np.unique(assoc.person_id[(assoc.frame == f) & (assoc.n_views > 1)])) for f in frames])
    any_p = np.array([len(np.unique(assoc.person_id[assoc.frame == f])) for f in frames])
    print(f"frames: {len(frames)}; 3D persons per frame {_histogram(multi)}; "
          f"persons with any row per frame {_histogram(any_p)}")
    bad_frames = np.unique(assoc.frame[wrong])
    if len(bad_frames):
        runs = _runs(bad_frames)
        print(f"frames with a wrong row: {len(bad_frames)} in {len(runs)} runs: {runs[:20]}")
    unassoc = np.setdiff1d(np.arange(len(kp)), assoc.row)
    if len(unassoc):
        print(f"detections not associated: {len(unassoc)}, by camera "
              f"{dict(zip(*[a.tolist() for a in np.unique(kp.camera[unassoc], return_counts=True)]))}, "
              f"frames {_runs(np.unique(kp.frame[unassoc]))[:15]}")
    if verbose:
        for f in bad_frames[:30]:
            sel = (assoc.frame == f)
            print(f"  frame {f}: " + ", ".join(f"{c}/t{t}->p{p}(true {tr}, v{v})" for c, t, p, tr, v in zip(
                assoc.camera[sel], assoc.track_id[sel], assoc.person_id[sel], truth[sel], assoc.n_views[sel])))


def joints_diagnostics(joints: Joints3D, assoc: Association, gt_frames: np.ndarray) -> None:
    src = joints.source
    counts = {s.name.lower(): float((src == s).mean()) for s in Source}
    print("joint sources: " + ", ".join(f"{k} {v:.3f}" for k, v in counts.items()))
    present = (src != Source.MISSING).any(axis=-1)  # (T, P)
    on_grid = np.isin(gt_frames, joints.frame)
    print(f"estimate frames {joints.frame.min()}..{joints.frame.max()} ({len(joints.frame)}) vs truth "
          f"{gt_frames.min()}..{gt_frames.max()} ({len(gt_frames)}): truth frames off the estimate grid "
          f"{(~on_grid).sum()}")
    for k, pid in enumerate(joints.person_id):
        missing = joints.frame[~present[:, k]]
        if not len(missing):
            continue
        mine = assoc.person_id == pid
        views = np.array([assoc.n_views[mine & (assoc.frame == f)].max(initial=0) for f in missing])
        why = {"no detection associated": missing[views == 0], "2D only (1 view)": missing[views == 1],
               "triangulable but rejected / EKF not confident": missing[views >= 2]}
        print(f"  person {pid}: frames with no joint: " + "; ".join(f"{k} {_runs(v)[:10]}" for k, v in why.items()
                                                                    if len(v)))


def _histogram(values: np.ndarray) -> dict[int, int]:
    vals, counts = np.unique(values, return_counts=True)
    return dict(zip(vals.tolist(), counts.tolist()))


def _runs(frames: np.ndarray) -> list[tuple[int, int]]:
    if not len(frames):
        return []
    cut = np.flatnonzero(np.diff(frames) > 1)
    starts = np.concatenate([[frames[0]], frames[cut + 1]])
    stops = np.concatenate([frames[cut], [frames[-1]]])
    return [(int(a), int(b)) for a, b in zip(starts, stops)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bout", default="demo01")
    parser.add_argument("--camset", default="all", help="a camera set name of config.yaml or a comma list")
    parser.add_argument("--frames", type=int, default=None, help="only the first N frames")
    parser.add_argument("--verbose", action="store_true")
    args = parser.parse_args()
    with small_bout.bout_dir(args.bout, seconds=3.0) as bout_dir:
        run(args, bout_dir)


def run(args: argparse.Namespace, bout_dir: Path) -> None:
    meta = json.loads((bout_dir / "bout.json").read_text())
    all_cams = [c["name"] for c in meta["cameras"]]
    cameras = CAMERA_SETS.get(args.camset, args.camset.split(",")) or all_cams
    rig = read_calibration(bout_dir / "calibration.toml", "toml").subset(all_cams).subset(cameras)
    kp = build_keypoints(bout_dir, args.bout, cameras)
    if args.frames:
        kp = kp.select(kp.frame < args.frames)
    gt = read_ground_truth_joints(bout_dir / "ground_truth")
    if args.frames:
        keep = gt.frame < args.frames
        gt = type(gt)(gt.frame[keep], gt.person_id, gt.points[keep])
    n_persons = int(meta.get("n_boxers", gt.points.shape[1]))
    n_frames = len(np.unique(kp.frame))

    t0 = time.perf_counter()
    assoc = associate(kp, rig, AssociationSettings(n_persons=n_persons))
    t_assoc = time.perf_counter() - t0
    t0 = time.perf_counter()
    joints = triangulate_bout(kp, assoc, rig, TriangulationSettings(), fps_hz=float(meta["fps"]), bout=args.bout)
    t_tri = time.perf_counter() - t0

    print(f"== {args.bout} / {args.camset} ({','.join(cameras)}): {n_frames} frames, {len(kp)} detections")
    print(f"associate {t_assoc:.2f} s ({n_frames / t_assoc:.0f} frames/s); "
          f"triangulate_bout {t_tri:.2f} s ({n_frames / t_tri:.0f} frames/s)")
    association_diagnostics(assoc, true_person_of_rows(kp, bout_dir), kp, args.verbose)
    joints_diagnostics(joints, assoc, gt.frame)
    metrics = triangulation_metrics(joints, gt)
    print("metrics: " + json.dumps({k: (round(v, 4) if isinstance(v, float) else v) for k, v in metrics.items()}))


if __name__ == "__main__":
    main()
