"""The fit on a bout of non-boxing motion against a boxing bout (issue 16, "Must show": a synthetic bout of
non-boxing motion fits within 5 mm of the boxing bouts' error), through the real workflow up to the fit.

Two synthetic bouts made by the workflow's ``synth`` rule with the same seed, cameras, length, frame rate and
resolution: ``boxing`` (``repertoire: boxing``, the boxing generator) and ``general`` (``repertoire: general``:
standing, walking, turning, bending, reaching, squatting, arms overhead, sitting-like poses and idling,
``ringcap.synth.general``). Their 2D source is ``ground_truth`` (the true 2D through the default ``noise2d`` model,
no detector or 2D pose model), so the figures measure the 3D stages alone. The repository's files are copied into a
scratch directory (``.venv`` linked; the run uses the copy's library, not a tree being edited) and ``snakemake
--cores N`` runs synth, ingest, 2D, association, triangulation, segment plan, shape pass and fit for camera set
``all`` (the targets are ``results/fit/{bout}/all.metrics.json``: no ground, physics, QA or export).

``--priors boxing,mixed`` fits twice: with the shipped boxing priors (config ``fit.gmm_path`` / ``fit.vposer_path``
null) and with the mixed pair in ``src/ringcap/fit/assets`` (``ringcap_gmm_mixed.npz``, ``ringcap_vposer_mixed
.pt``, given by a second ``--configfile``). The second run re-does only the fit's jobs (shape pass, segment fits,
join: their ``fit`` params changed); each prior's metrics are copied to ``figures/{prior}/{bout}.json``. Printed
per bout and prior, from ``results/fit/{bout}/all.metrics.json``: the fit's ``mpjpe_mm`` (fitted vs true COCO-17),
``mpjpe_smpl24_mm``, ``pve_mm`` (mean vertex distance to the true mesh), the triangulation's
``triangulated_mpjpe_mm``, and general - boxing for each; the claim holds where the fit's general - boxing
``mpjpe_mm`` is at most ``--within-mm`` (5 mm).

    .venv/bin/python tests/benchmarks/fit_repertoire.py [--seconds 4] [--seed 1] [--width 320 --height 240]
        [--cameras 4] [--priors boxing,mixed] [--workdir DIR] [--cores 2]

A ``--workdir`` that holds an earlier run is reused (Snakemake re-runs only what changed). The 2D noise is drawn per
bout and camera (``stable_seed(bout, camera)``), so the two bouts' noise draws differ, but not its model.

Measured (18 December 2026, a shared 2-core machine beside other helpers' jobs, load 2-3; 4 s, 30 fps, 4 cameras
320x240, ``--priors boxing,mixed``, ``--cores 2``), fit ``mpjpe_mm`` / ``mpjpe_smpl24_mm`` / ``pve_mm`` /
``triangulated_mpjpe_mm``, mm (gen-box: general - boxing):

    seed prior   boxing bout               general bout              gen-box
    1    boxing  30.0 / 35.1 / 38.3 / 45.3  28.7 / 35.6 / 39.1 / 44.1  -1.4 / +0.5 / +0.8 / -1.3
    1    mixed   30.2 / 35.3 / 38.1 / 45.3  28.8 / 36.7 / 41.4 / 44.1  -1.4 / +1.4 / +3.3 / -1.3
    2    boxing  28.5 / 34.3 / 36.9 / 42.7  27.0 / 29.8 / 30.0 / 41.3  -1.6 / -4.5 / -6.9 / -1.4
    2    mixed   28.6 / 34.1 / 36.4 / 42.7  27.1 / 30.0 / 30.1 / 41.3  -1.5 / -4.1 / -6.3 / -1.4

So the general bout fits within 5 mm of the boxing bout with either prior (1.4-1.6 mm better). The prior moves the
fit's MPJPE by 0.1-0.2 mm here: a person's joints have 3.4-3.6 views on average and the data terms make ~94-99 % of
the loss (seed 1, shape pass, last stage: GMM + VPoser 1.3 % of the boxing bout's, 6.1 % of the general bout's with
the boxing prior, 3.1 % with the mixed one); the general bout's fit is better by about what its triangulation is
(-1.3 / -1.4 mm; its people stand 1.6x further apart). Wall time: 418 / 437 s to the fit with the boxing prior
(synth ~95 s per bout), 102 / 202 s for the mixed prior's re-fit. The 2D jitter (``noise2d.jitter_px`` 2 px) weighs
twice as much in metres at 320x240 as at the demo's 640x480.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_cost_sheet import copy_repository  # noqa: E402

ASSETS = Path("src/ringcap/fit/assets")  # in the copy
PRIOR_FILES = {"boxing": None, "mixed": ("ringcap_gmm_mixed.npz", "ringcap_vposer_mixed.pt")}
REPERTOIRES = ("boxing", "general")  # bout id = repertoire
KEYS = ("mpjpe_mm", "mpjpe_smpl24_mm", "pve_mm", "triangulated_mpjpe_mm")


def write_run_config(work: Path, args: argparse.Namespace) -> None:
    """The copy's config/config.yaml (the repository's, with the two synthetic bouts) and its sheet."""
    config_path = work / "config" / "config.yaml"
    config = yaml.safe_load(config_path.read_text(encoding="utf-8"))
    bout = {"seed": args.seed, "seconds": float(args.seconds), "fps": args.fps, "n_cameras": args.cameras,
            "width": args.width, "height": args.height}
    config.update(bouts="config/bouts.tsv", camera_sets={"all": []}, physics_camsets=[],
                  synthetic={r: {**bout, "repertoire": r} for r in REPERTOIRES})
    config_path.write_text(yaml.safe_dump(config, sort_keys=False), encoding="utf-8")
    cameras = ",".join(f"cam{i + 1:02d}" for i in range(args.cameras))
    columns = ("bout_id", "source2d", "cameras", "videos", "keypoints", "calibration", "calibration_format", "fps",
               "frame_offsets", "n_boxers", "ground_truth", "camera_sets")
    lines = ["\t".join(columns)]
    for r in REPERTOIRES:
        root = f"resources/synth/{r}"
        row = {"bout_id": r, "source2d": "ground_truth", "cameras": cameras, "videos": f"{root}/videos/{{camera}}.mp4",
               "keypoints": "", "calibration": f"{root}/calibration.toml", "calibration_format": "toml",
               "fps": f"{args.fps:g}", "frame_offsets": "", "n_boxers": "2", "ground_truth": f"{root}/ground_truth",
               "camera_sets": "all"}
        lines.append("\t".join(row[c] for c in columns))
    (work / "config" / "bouts.tsv").write_text("\n".join(lines) + "\n", encoding="utf-8")


def prior_config(work: Path, prior: str) -> Path | None:
    """A config file overriding fit.gmm_path / fit.vposer_path with ``prior``'s shipped files (None: defaults)."""
    if PRIOR_FILES[prior] is None:
        return None
    gmm, vposer = (str((work / ASSETS / name).resolve()) for name in PRIOR_FILES[prior])
    for path in (gmm, vposer):
        if not Path(path).is_file():
            sys.exit(f"prior {prior!r}: {path} missing")
    path = work / f"prior_{prior}.yaml"
    path.write_text(yaml.safe_dump({"fit": {"gmm_path": gmm, "vposer_path": vposer}}), encoding="utf-8")
    return path


def run_workflow(work: Path, cores: int, extra_config: Path | None, log_name: str) -> float:
    """Snakemake in the copy up to the fit metrics of both bouts (camera set ``all``); returns wall seconds."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(work / "src"),
                                                                      os.environ.get("PYTHONPATH")]))}
    targets = [f"results/fit/{r}/all.metrics.json" for r in REPERTOIRES]
    # config/config.yaml first (the Snakefile's), then the prior's override on top
    configs = ["--configfile", "config/config.yaml", *([str(extra_config)] if extra_config else [])]
    cmd = [str(work / ".venv" / "bin" / "snakemake"), "--cores", str(cores), *configs, "--", *targets]
    start = time.perf_counter()
    with open(work / log_name, "w", encoding="utf-8") as out:
        proc = subprocess.run(cmd, cwd=work, env=env, stdout=out, stderr=subprocess.STDOUT)
    if proc.returncode != 0:
        tail = (work / log_name).read_text(encoding="utf-8")[-5000:]
        sys.exit(f"snakemake failed ({proc.returncode}), log {work / log_name}:\n{tail}")
    return time.perf_counter() - start


def _fmt(value: float | None) -> str:
    return f"{value:8.1f}" if isinstance(value, (int, float)) else f"{'-':>8}"


def report(figures: dict[str, dict[str, dict]], within_mm: float) -> None:
    """One table row per prior and bout, then general - boxing, then the claim per prior."""
    print(f"\n{'prior':8} {'bout':10} " + " ".join(f"{k:>22}" for k in KEYS))
    for prior, per_bout in figures.items():
        for bout in REPERTOIRES:
            m = per_bout[bout]
            print(f"{prior:8} {bout:10} " + " ".join(f"{_fmt(m.get(k)):>22}" for k in KEYS))
        diff = {k: (per_bout["general"][k] - per_bout["boxing"][k]
                    if per_bout["general"].get(k) is not None and per_bout["boxing"].get(k) is not None else None)
                for k in KEYS}
        print(f"{prior:8} {'gen-box':10} " + " ".join(f"{_fmt(diff[k]):>22}" for k in KEYS))
    print()
    for prior, per_bout in figures.items():
        gap = per_bout["general"]["mpjpe_mm"] - per_bout["boxing"]["mpjpe_mm"]
        verdict = "holds" if gap <= within_mm else "does NOT hold"
        print(f"prior {prior}: fit mpjpe general {per_bout['general']['mpjpe_mm']:.1f} mm vs boxing "
              f"{per_bout['boxing']['mpjpe_mm']:.1f} mm, general - boxing {gap:+.1f} mm: "
              f"'within {within_mm:g} mm' {verdict}")
    if len(figures) == 2 and set(figures) == {"boxing", "mixed"}:
        b, m = figures["boxing"], figures["mixed"]
        print("mixed - boxing prior, fit mpjpe: " + ", ".join(
            f"{bout} {m[bout]['mpjpe_mm'] - b[bout]['mpjpe_mm']:+.1f} mm" for bout in REPERTOIRES))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=4.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--fps", type=float, default=30.0)
    ap.add_argument("--cameras", type=int, default=4)
    ap.add_argument("--width", type=int, default=320, help="render width, px (visibility only: 2D is the truth's)")
    ap.add_argument("--height", type=int, default=240)
    ap.add_argument("--priors", default="boxing", help="comma-separated, of: " + ", ".join(PRIOR_FILES))
    ap.add_argument("--within-mm", type=float, default=5.0, help="the claim: general - boxing fit MPJPE at most this")
    ap.add_argument("--workdir", type=Path, default=None, help="scratch directory (reused if it holds a run)")
    ap.add_argument("--cores", type=int, default=2)
    args = ap.parse_args()
    priors = [p for p in args.priors.split(",") if p]
    unknown = sorted(set(priors) - set(PRIOR_FILES))
    if unknown or not priors:
        ap.error(f"--priors: unknown {unknown} (choose from {sorted(PRIOR_FILES)})")

    work = args.workdir or Path(tempfile.mkdtemp(prefix="fit_repertoire_"))
    if not (work / "Snakefile").is_file():
        copy_repository(work)
    write_run_config(work, args)
    print(f"two bouts (seed {args.seed}, {args.seconds:g} s at {args.fps:g} fps, {args.cameras} cameras "
          f"{args.width}x{args.height}, 2D ground_truth + noise2d) in {work}")
    figures: dict[str, dict[str, dict]] = {}
    total = time.perf_counter()
    for prior in priors:
        wall = run_workflow(work, args.cores, prior_config(work, prior), f"snakemake_{prior}.out")
        figures[prior] = {}
        for bout in REPERTOIRES:
            source = work / "results" / "fit" / bout / "all.metrics.json"
            kept = work / "figures" / prior / f"{bout}.json"
            kept.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, kept)
            figures[prior][bout] = json.loads(kept.read_text(encoding="utf-8"))
        frames = {b: figures[prior][b].get("frames") for b in REPERTOIRES}
        print(f"prior {prior}: workflow {wall:.0f} s (frames {frames})")
    print(f"total {time.perf_counter() - total:.0f} s")
    report(figures, args.within_mm)
    print(f"\n(results kept in {work}; per prior in {work / 'figures'})")


if __name__ == "__main__":
    main()
