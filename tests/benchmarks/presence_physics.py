"""People who come and go, through the real workflow up to physics (issue 15, "Must show: Presence").

Two bouts made from one synthetic ring bout, 2D from imported COCO-17 JSON (the keypoints source) written from its
true 2D keypoints (exact, confidence 0.9):

* ``absent``: boxer 1 is cut from every camera's 2D for ``--absent-s`` seconds (default 2 s) in the middle;
* ``third``: a third person (boxer 0's true motion moved ``--offset-m`` to the side of the ring, projected into
  every camera) is present for part of the bout only (``--third-from`` .. ``--third-to`` seconds).

Both run through ingest, 2D import, association, triangulation, fit and physics (``--cores``, default 2) in a
scratch directory; the script prints the physics stage's metrics per person (``results/physics/{bout}/all.metrics
.json``: present frames, gap to the fit, gap to the truth against the fit's, penetration, floor, falls). The truth of
the ``third`` bout has the third person added (the moved motion over every frame; metrics count present frames
only).

    .venv/bin/python tests/benchmarks/presence_physics.py [--seconds 4.5] [--workdir DIR] [--cores 2]

It needs several CPU minutes (physics costs ~10 s of CPU per bout-second for two boxers). The association re-links
a boxer after at most ``association.reid_max_gap_frames`` (default 30, 1 s): the script raises it to ``--reid-gap-s``
(3 s). With the default, the boxer came back as a new track and the association (n_boxers 2) kept only his frames
after the gap (97..134), so physics saw a boxer who enters late instead of one who leaves and comes back.

Measured (4.5 s, seed 1, 4 cameras 320x240, 18 December 2026, a shared 2-core machine), per person: ``absent``
(boxer 1 out of view over frames 37..96; the fit has him on 0..42 and 91..134, the triangulation's filter carrying
him 6 frames into the gap on each side): present frames 135 / 87, physics within 11.9 / 15.3 mm of the fit, 4.1 /
5.6 mm further from the truth than the fit, penetration 0, floor 0 (the fit 72 / 77 mm into it), falls 0, residual
8.0 / 8.4 % body weight; physics 163 s. ``third`` (the third person on frames 30..104, the fit 24..109): present
frames 135 / 135 / 86, within 11.8 / 11.4 / 14.8 mm of the fit, 3.5 / 4.3 / 3.5 mm further from the truth than the
fit, penetration 0, floor 0, falls 0; physics 483 s (beside other jobs).
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tests"))

from support import synthetic_bout_row, write_config, write_sheet  # noqa: E402

from ringcap.io import ground_truth as gt  # noqa: E402
from ringcap.io.calibration import read_calibration  # noqa: E402

KEYS = ("present_frames", "mpjpe_ref_mm", "reference_correction_mm", "mpjpe_mm", "kinematic_mpjpe_mm",
        "penetration_max_mm", "kinematic_penetration_max_mm", "floor_penetration_max_mm",
        "kinematic_floor_penetration_max_mm", "falls", "lost_frames", "residual_force_pct_median")


def _record(frame: int, xy: np.ndarray, ok: np.ndarray) -> dict:
    kps = np.stack([np.where(ok, xy[:, 0], 0), np.where(ok, xy[:, 1], 0), np.where(ok, 0.9, 0.0)], -1)
    return {"image_id": frame, "frame": frame, "keypoints": kps.reshape(-1).round(3).tolist(), "score": 0.9,
            "category_id": 1}


def write_keypoints(bout_dir: Path, out_dir: Path, absent: dict[int, range] | None = None,
                    extra: dict[int, np.ndarray] | None = None) -> None:
    """Per-camera COCO-17 JSON from the bout's true 2D; ``absent`` person -> frames cut from every camera;
    ``extra`` frame -> (C, 17, 2) px of an added person in each camera (rig order; NaN outside the image)."""
    table = gt.read_ground_truth(bout_dir / "ground_truth" / "keypoints2d.parquet", gt.KIND_KEYPOINTS2D)
    cams = table["camera"].cast("string").to_numpy(zero_copy_only=False)
    xs, ys = gt.fixed_list_to_numpy(table["x_px"], (17,)), gt.fixed_list_to_numpy(table["y_px"], (17,))
    visible = gt.fixed_list_to_numpy(table["visible"], (17,))
    persons, frames = table["person"].to_numpy(), table["bout_frame"].to_numpy()
    out_dir.mkdir(parents=True, exist_ok=True)
    names = sorted(set(cams))
    for c, cam in enumerate(names):
        records = []
        for i in np.flatnonzero(cams == cam):
            if int(frames[i]) in (absent or {}).get(int(persons[i]), ()):
                continue
            ok = np.isfinite(xs[i]) & visible[i]
            if ok.sum() >= 5:
                records.append(_record(int(frames[i]), np.stack([xs[i], ys[i]], -1), ok))
        for frame, pixels in (extra or {}).items():
            ok = np.all(np.isfinite(pixels[c]), axis=-1)
            if ok.sum() >= 5:
                records.append(_record(frame, pixels[c], ok))
        (out_dir / f"{cam}.json").write_text(json.dumps(records))


def third_person(bout_dir: Path, offset_m: np.ndarray, frames: range, truth_dir: Path) -> dict[int, np.ndarray]:
    """Boxer 0's true motion moved by ``offset_m`` (3,) m: its 2D in every camera on ``frames`` (frame -> (C, 17,
    2) px, NaN outside the image) and a copy of the truth with it as person 2 (every frame) in ``truth_dir``."""
    source = bout_dir / "ground_truth"
    truth_dir.mkdir(parents=True, exist_ok=True)
    for name in ("keypoints2d.parquet",):
        shutil.copy2(source / name, truth_dir / name)
    rig = read_calibration(bout_dir / "calibration.toml")
    joints = gt.read_ground_truth(source / "joints3d.parquet", gt.KIND_JOINTS3D)
    p0 = joints.filter(pc.equal(joints["person"], 0))
    smpl24 = gt.fixed_list_to_numpy(p0["smpl24_m"], (24, 3)) + offset_m
    coco17 = gt.fixed_list_to_numpy(p0["coco17_m"], (17, 3)) + offset_m
    frame = p0["frame"].to_numpy()
    moved = gt.joints3d_table(frame, np.full(len(frame), 2), smpl24, coco17)
    gt.write_ground_truth(pa.concat_tables([joints, moved.cast(joints.schema)]), truth_dir / "joints3d.parquet",
                          gt.KIND_JOINTS3D, {})
    smpl = gt.read_ground_truth(source / "smpl.parquet", gt.KIND_SMPL)
    s0 = smpl.filter(pc.equal(smpl["person"], 0))
    transl = gt.fixed_list_to_numpy(s0["transl"], (3,)) + offset_m
    s2 = s0.set_column(s0.schema.get_field_index("person"), "person", pa.array(np.full(len(s0), 2), pa.int8()))
    s2 = s2.set_column(s2.schema.get_field_index("transl"), "transl",
                       pa.FixedSizeListArray.from_arrays(pa.array(transl.reshape(-1), pa.float64()), 3))
    gt.write_ground_truth(pa.concat_tables([smpl, s2.cast(smpl.schema)]), truth_dir / "smpl.parquet", gt.KIND_SMPL,
                          {})
    out = {}
    for t, f in enumerate(frame):
        if int(f) in frames:
            px = rig.project(coco17[t])  # (C, 17, 2)
            size = np.array([cam.image_size for cam in rig.cameras], dtype=float)[:, None]
            inside = np.all((px >= 0) & (px <= size - 1), axis=-1)
            out[int(f)] = np.where(inside[..., None], px, np.nan)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=4.5)
    ap.add_argument("--absent-s", type=float, default=2.0, help="boxer 1 cut from every camera for this long")
    ap.add_argument("--third-from", type=float, default=1.0, help="the third person enters at this second")
    ap.add_argument("--third-to", type=float, default=3.5, help="and leaves at this second")
    ap.add_argument("--offset-m", type=float, default=2.5, help="the third person this far beside boxer 0 (x)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--workdir", type=Path, default=None)
    ap.add_argument("--cores", type=int, default=2)
    ap.add_argument("--bouts", default="absent,third")
    ap.add_argument("--reid-gap-s", type=float, default=3.0,
                    help="association.reid_max_gap_frames (and reid_max_distance_m 2 m): re-link a boxer after "
                         "this long out of every view; 0: the config's default (1 s, see the module docstring)")
    args = ap.parse_args()
    from ringcap.synth import SynthSettings, synthesize_bout

    work = args.workdir or Path(tempfile.mkdtemp(prefix="presence_physics_"))
    work.mkdir(parents=True, exist_ok=True)
    fps = 30.0
    synth = work / "synth" / "presence"
    t0 = time.perf_counter()
    if not (synth / "bout.json").is_file():
        synthesize_bout(SynthSettings("presence", args.seed, args.seconds, fps=fps, n_cameras=4, width=320,
                                      height=240), synth)
    n = int(round(args.seconds * fps))
    rows = []
    wanted = args.bouts.split(",")
    if "absent" in wanted:
        mid, half = n // 2, int(round(args.absent_s * fps)) // 2
        gone = range(mid - half, mid + half)
        write_keypoints(synth, work / "absent", absent={1: gone})
        row = synthetic_bout_row(synth, "absent")
        row.update(source2d="keypoints", keypoints=f"{work / 'absent'}/{{camera}}.json", keypoints_format="coco17")
        rows.append(row)
        print(f"absent: boxer 1 cut from every camera over frames {gone.start}..{gone.stop - 1} of {n}")
    if "third" in wanted:
        here = range(int(round(args.third_from * fps)), int(round(args.third_to * fps)))
        extra = third_person(synth, np.array([args.offset_m, 0.0, 0.0]), here, work / "third_truth")
        write_keypoints(synth, work / "third", extra=extra)
        row = synthetic_bout_row(synth, "third")
        row.update(source2d="keypoints", keypoints=f"{work / 'third'}/{{camera}}.json", keypoints_format="coco17",
                   ground_truth=str(work / "third_truth"), n_boxers="3")
        rows.append(row)
        seen = np.mean([np.sum(np.isfinite(p[..., 0]).sum(-1) >= 5) for p in extra.values()])
        print(f"third: a third person over frames {here.start}..{here.stop - 1} of {n}, "
              f"{args.offset_m} m beside boxer 0, seen by {seen:.1f} cameras on average")
    write_sheet(work / "bouts.tsv", rows)
    association = ({"reid_max_gap_frames": int(round(args.reid_gap_s * fps)), "reid_max_distance_m": 2.0}
                   if args.reid_gap_s and "absent" in wanted else {})
    write_config(work / "config.yaml", work / "bouts.tsv", physics_camsets=["all"],
                 **({"association": association} if association else {}))
    print(f"synthesised and written in {time.perf_counter() - t0:.0f} s; running the workflow in {work}")
    t0 = time.perf_counter()
    targets = [f"results/physics/{r['bout_id']}/all.metrics.json" for r in rows]
    cmd = [str(Path(sys.executable).with_name("snakemake")), "--snakefile", str(REPO / "Snakefile"), "--directory",
           str(work), "--configfile", str(work / "config.yaml"), "--cores", str(args.cores), *targets]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit(f"snakemake failed ({proc.returncode}):\n{proc.stdout[-3000:]}\n{proc.stderr[-5000:]}")
    print(f"workflow to physics: {time.perf_counter() - t0:.0f} s")
    for r in rows:
        metrics = json.loads((work / "results" / "physics" / r["bout_id"] / "all.metrics.json").read_text())
        print(f"\n== {r['bout_id']}: {metrics['frames']} frames, {metrics['persons']} persons, present "
              f"person-frames {metrics['present_frames']}, physics {metrics.get('seconds', float('nan')):.0f} s")
        for pid, fig in [("all", metrics), *metrics["per_person"].items()]:
            gap = (fig["mpjpe_mm"] - fig["kinematic_mpjpe_mm"]) if fig.get("mpjpe_mm") is not None else None
            shown = ", ".join(f"{k} {fig[k]:.1f}" if isinstance(fig.get(k), float) else f"{k} {fig.get(k)}"
                              for k in KEYS if k in fig)
            print(f"  person {pid}: {shown}" + (f", gap to truth vs fit {gap:+.1f} mm" if gap is not None else ""))
    print(f"\n(results kept in {work})")


if __name__ == "__main__":
    main()
