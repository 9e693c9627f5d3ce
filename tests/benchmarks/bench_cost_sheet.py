"""Cost sheet of the workflow (issue 19): per stage (rule), CPU seconds per bout-second and peak memory, on one
synthetic bout run end to end; prints figures (a table, then JSON), not a test.

    .venv/bin/python tests/benchmarks/bench_cost_sheet.py [SECONDS ...] [--cores 2] [--segment-length S]
        [--overlap S] [--synth-cache DIR] [--workdir DIR] [--keep] [--json PATH] [--compare JSON ...]

For each bout length (default 10 s, so that ``make bench`` stays minutes; the README's figure is ``180``, and
``60 180`` adds the ratio of each rule's peak memory between the two lengths) the script copies the repository's
files (tracked and untracked, not ignored; ``.venv`` linked) into a scratch directory, writes a config with ONE
synthetic bout (demo01's seed, 4 cameras 640x480, 30 fps, two boxers; camera set ``all`` with physics) whose 2D
source is ``ground_truth`` (the true 2D through the ``noise2d`` model: no detector or 2D pose model runs) and runs
``snakemake --cores N`` on it. The synth stage renders the person ids and depth (the ground truth's visibility and
masks come from them) but writes blank videos (``synthetic.<bout>.videos: blank``: grey frames, which ingest
probes like any video; no colour render); its row is in the sheet, and the totals are given with and without it
(a real bout is not synthesised; with colour renders synthesis cost 39 CPU s per bout-second at 20 s).
``--synth-cache DIR`` keeps each synthesised bout in DIR and later runs of that length read it instead (no synth
job: the way to compare two segmentations of a 180 s bout without rendering it twice). ``--segment-length`` /
``--overlap`` set config ``segments: {length_s, overlap_s}`` (only when given: the workflow's own default applies
otherwise).

Every job writes a Snakemake benchmark TSV (benchmarks/<stage>/...); the sheet groups them by the rule that wrote
them (read from Snakemake's job listing, whatever rules ran, e.g. per-segment fit and physics jobs) and prints per
rule: jobs, CPU s (sum of cpu_time), CPU s per bout-second, wall s (sum over jobs, and the longest job), peak memory
(max of max_rss over the rule's jobs, MiB: one job's, so a per-segment rule's peak is a segment's), and the
projected core-hours for 10 hours of bouts (CPU s per bout-second x 36000 s / 3600). Snakemake samples a job every
0.5 s for its first 15 s, then every 30 s: a long job's CPU time is short by up to 30 s of its end and a brief peak
of memory can be missed.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[2]
BOUT = "cost"
CAMERAS = ("cam01", "cam02", "cam03", "cam04")
BOUT_HOURS = 10.0  # the projection: core-hours for this many hours of bouts
NOT_A_BOUT_COST = ("synth",)  # rules a real bout does not run (the totals are also given without them)


@dataclass(frozen=True)
class RuleCost:
    """One rule's jobs in one run: CPU and wall seconds summed over its jobs, peak RSS of its largest job (MiB)."""

    rule: str
    jobs: int
    cpu_s: float
    cpu_s_per_bout_s: float
    wall_s: float
    longest_job_s: float
    peak_rss_mib: float
    unmeasured_jobs: int  # jobs too short for one sample (cpu_time / max_rss "NA")


def copy_repository(target: Path) -> None:
    """The repository's tracked and untracked (not ignored) files into ``target``, ``.venv`` linked."""
    files = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=REPO,
                           check=True, capture_output=True).stdout
    target.mkdir(parents=True, exist_ok=True)
    pack = subprocess.Popen(["tar", "--null", "-T", "-", "-c", "--ignore-failed-read"], cwd=REPO,
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
    unpack = subprocess.Popen(["tar", "-x", "-C", str(target)], stdin=pack.stdout)
    pack.stdout.close()
    pack.communicate(files)  # (a file deleted since ls-files is skipped: --ignore-failed-read)
    if unpack.wait() != 0:
        raise RuntimeError(f"copying {REPO} into {target} failed")
    (target / ".venv").symlink_to(REPO / ".venv")


def write_run_config(workdir: Path, seconds: float, segments: dict | None, synthesised: Path | None) -> None:
    """The copy's config/config.yaml (the repository's, with one synthetic bout) and its sheet config/bouts.tsv.
    With ``synthesised`` (a directory the synth rule wrote earlier) the sheet reads that bout and nothing is
    synthesised; otherwise the synth rule makes it."""
    config_path = workdir / "config" / "config.yaml"
    config = yaml.safe_load(config_path.read_text(encoding="utf-8"))
    # demo01's settings (config/config.yaml), at this length
    synthetic = {BOUT: {"seed": 1, "seconds": float(seconds), "fps": 30, "n_cameras": len(CAMERAS), "width": 640,
                        "height": 480, "videos": "blank"}}
    config.update(bouts="config/bouts.tsv", camera_sets={"all": []}, physics_camsets=["all"],
                  synthetic={} if synthesised else synthetic)
    if segments is not None:
        config["segments"] = segments
    config_path.write_text(yaml.safe_dump(config, sort_keys=False), encoding="utf-8")
    root = str(synthesised) if synthesised else f"resources/synth/{BOUT}"
    row = {"bout_id": BOUT, "source2d": "ground_truth", "cameras": ",".join(CAMERAS),
           "videos": f"{root}/videos/{{camera}}.mp4", "keypoints": "", "calibration": f"{root}/calibration.toml",
           "calibration_format": "toml", "fps": "30", "frame_offsets": "", "n_boxers": "2",
           "ground_truth": f"{root}/ground_truth", "camera_sets": "all"}
    with open(workdir / "config" / "bouts.tsv", "w", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, list(row), delimiter="\t", lineterminator="\n")
        writer.writeheader()
        writer.writerow(row)


def run_workflow(workdir: Path, cores: int) -> float:
    """``snakemake --cores`` in the copy (its own library first on the path); returns the run's wall seconds. Its
    output goes to ``workdir/snakemake.out`` (the job listing names each job's rule and benchmark file)."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(workdir / "src"),
                                                                      os.environ.get("PYTHONPATH")]))}
    env.setdefault("MUJOCO_GL", "egl")
    env.setdefault("PYOPENGL_PLATFORM", "egl")
    snakemake = str(workdir / ".venv" / "bin" / "snakemake")
    start = time.perf_counter()
    with open(workdir / "snakemake.out", "w", encoding="utf-8") as out:
        proc = subprocess.run([snakemake, "--cores", str(cores)], cwd=workdir, env=env, stdout=out,
                              stderr=subprocess.STDOUT)
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        tail = (workdir / "snakemake.out").read_text(encoding="utf-8")[-5000:]
        sys.exit(f"snakemake failed ({proc.returncode}) in {workdir}:\n{tail}")
    return wall


def benchmark_rules(listing: str) -> dict[str, str]:
    """Benchmark path -> rule, from Snakemake's job listing ("rule NAME:" ... "benchmark: PATH")."""
    found = {}
    for rule, body in re.findall(r"^(?:local)?(?:rule|checkpoint) (\w+):\n((?:[ \t]+.*\n?)*)", listing, re.M):
        bench = re.search(r"^\s+benchmark: (.*)$", body, re.M)
        if bench:
            found[bench.group(1).strip()] = rule
    return found


def _number(value: str) -> float | None:
    try:
        x = float(value)
    except (TypeError, ValueError):
        return None  # "NA": the job ended before Snakemake's first sample
    return x if math.isfinite(x) else None


def cost_sheet(workdir: Path, seconds: float) -> list[RuleCost]:
    """Every benchmarks/**/*.tsv of a finished run, grouped by rule (the rule that wrote it, else the directory
    under benchmarks/), in the order the rules first appear in the run."""
    rules = benchmark_rules((workdir / "snakemake.out").read_text(encoding="utf-8"))
    order = list(dict.fromkeys(rules.values()))
    rows: dict[str, list[dict[str, str]]] = {}
    for path in sorted((workdir / "benchmarks").rglob("*.tsv")):
        relative = path.relative_to(workdir).as_posix()
        rule = rules.get(relative, path.relative_to(workdir / "benchmarks").parts[0])
        with open(path, newline="", encoding="utf-8") as fh:
            rows.setdefault(rule, []).extend(csv.DictReader(fh, delimiter="\t"))
    sheet = []
    for rule in sorted(rows, key=lambda r: (order.index(r) if r in order else len(order), r)):
        jobs = rows[rule]
        cpu = [_number(j["cpu_time"]) for j in jobs]
        rss = [_number(j["max_rss"]) for j in jobs]
        wall = [_number(j["s"]) or 0.0 for j in jobs]
        cpu_s = sum(c for c in cpu if c is not None)
        sheet.append(RuleCost(rule, len(jobs), cpu_s, cpu_s / seconds, sum(wall), max(wall),
                              max((r for r in rss if r is not None), default=0.0),
                              sum(c is None or r is None for c, r in zip(cpu, rss))))
    return sheet


def totals(sheet: list[RuleCost], seconds: float, skip: tuple[str, ...] = ()) -> dict:
    kept = [r for r in sheet if r.rule not in skip]
    cpu = sum(r.cpu_s for r in kept)
    return {"jobs": sum(r.jobs for r in kept), "cpu_s": cpu, "cpu_s_per_bout_s": cpu / seconds,
            "wall_s": sum(r.wall_s for r in kept), "peak_rss_mib": max((r.peak_rss_mib for r in kept), default=0.0),
            f"core_hours_per_{BOUT_HOURS:g}h_of_bouts": cpu / seconds * BOUT_HOURS * 3600 / 3600}


def print_sheet(sheet: list[RuleCost], summary: dict) -> None:
    s = summary
    print(f"\n== cost sheet: one {s['bout_seconds']:g} s synthetic bout, 2 boxers, 4 cameras 640x480 at 30 fps, "
          f"camera set all, 2D source ground_truth, --cores {s['cores']}, segments {s['segments'] or 'default'}; "
          f"run wall {s['run_wall_s']:.0f} s")
    head = f"{'rule':<28}{'jobs':>5}{'CPU s':>10}{'CPU s/bout-s':>14}{'wall s':>9}{'longest s':>11}{'peak MiB':>10}"
    print(head)
    print("-" * len(head))
    for r in sheet:
        note = f"  ({r.unmeasured_jobs} job(s) ended before a sample)" if r.unmeasured_jobs else ""
        print(f"{r.rule:<28}{r.jobs:>5}{r.cpu_s:>10.1f}{r.cpu_s_per_bout_s:>14.2f}{r.wall_s:>9.1f}"
              f"{r.longest_job_s:>11.1f}{r.peak_rss_mib:>10.0f}{note}")
    print("-" * len(head))
    key = f"core_hours_per_{BOUT_HOURS:g}h_of_bouts"
    for label, t in (("total", s["total"]), ("total without synth", s["total_without_synth"])):
        print(f"{label:<28}{t['jobs']:>5}{t['cpu_s']:>10.1f}{t['cpu_s_per_bout_s']:>14.2f}{t['wall_s']:>9.1f}"
              f"{'':>11}{t['peak_rss_mib']:>10.0f}   -> {t[key]:.1f} core-hours per {BOUT_HOURS:g} h of bouts")


def measure(seconds: float, args: argparse.Namespace) -> dict:
    segments = None
    if args.segment_length is not None or args.overlap is not None:
        segments = {k: v for k, v in (("length_s", args.segment_length), ("overlap_s", args.overlap))
                    if v is not None}
    workdir = (args.workdir / f"bout_{seconds:g}s" if args.workdir
               else Path(tempfile.mkdtemp(prefix=f"cost_sheet_{seconds:g}s_")))
    if workdir.exists() and any(workdir.iterdir()):
        sys.exit(f"{workdir} is not empty: give an empty or new --workdir")
    cached = args.synth_cache / f"{BOUT}_{seconds:g}s" if args.synth_cache else None
    reuse = cached is not None and (cached / "bout.json").is_file()
    copy_repository(workdir)
    write_run_config(workdir, seconds, segments, cached.resolve() if reuse else None)
    print(f"running the workflow on a {seconds:g} s bout in {workdir} (log: {workdir / 'snakemake.out'})"
          + (f", the bout synthesised earlier in {cached}" if reuse else "") + " ...", flush=True)
    try:
        wall = run_workflow(workdir, args.cores)
        sheet = cost_sheet(workdir, seconds)
        if cached is not None and not reuse:
            keep_synthesised(workdir / "resources" / "synth" / BOUT, cached)
    finally:
        if not args.keep and not args.workdir:
            shutil.rmtree(workdir, ignore_errors=True)
    summary = {"bout_seconds": seconds, "cores": args.cores, "segments": segments, "run_wall_s": wall,
               "synthesised_earlier": str(cached) if reuse else None,
               "stages": {r.rule: {k: v for k, v in asdict(r).items() if k != "rule"} for r in sheet},
               "total": totals(sheet, seconds), "total_without_synth": totals(sheet, seconds, NOT_A_BOUT_COST)}
    print_sheet(sheet, summary)
    return summary


def keep_synthesised(source: Path, cached: Path) -> None:
    """A copy of the synthesised bout as ``cached`` (copied beside it, then renamed: never a partial bout)."""
    cached.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{cached.name}.", dir=cached.parent))
    shutil.copytree(source, tmp / cached.name)
    os.replace(tmp / cached.name, cached)
    tmp.rmdir()


def memory_ratios(short: dict, long: dict) -> dict[str, float]:
    """Rule -> peak RSS of the longer bout / the shorter one (rules in both runs)."""
    return {rule: long["stages"][rule]["peak_rss_mib"] / cost["peak_rss_mib"]
            for rule, cost in short["stages"].items()
            if rule in long["stages"] and cost["peak_rss_mib"] > 0}


def marginal_cpu(short: dict, long: dict) -> dict[str, float]:
    """Rule -> CPU s per added bout-second between the two runs (rules in both), and the total's."""
    span = long["bout_seconds"] - short["bout_seconds"]
    if span <= 0:
        return {}
    rules = {r: (short["stages"][r]["cpu_s"], long["stages"][r]["cpu_s"]) for r in short["stages"]
             if r in long["stages"]}
    rules["total_without_synth"] = (short["total_without_synth"]["cpu_s"], long["total_without_synth"]["cpu_s"])
    return {r: (b - a) / span for r, (a, b) in rules.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("seconds", type=float, nargs="*",
                    help="bout length(s), s (default 10 unless --compare is given; the README's figure: 180)")
    ap.add_argument("--cores", type=int, default=2)
    ap.add_argument("--segment-length", type=float, default=None, help="config segments.length_s, s")
    ap.add_argument("--overlap", type=float, default=None, help="config segments.overlap_s, s")
    ap.add_argument("--workdir", type=Path, default=None, help="keep the runs in DIR/bout_<seconds>s")
    ap.add_argument("--keep", action="store_true", help="keep the scratch directories")
    ap.add_argument("--synth-cache", type=Path, default=None, metavar="DIR",
                    help="keep each synthesised bout in DIR (cost_<seconds>s) and reuse it in later runs: the "
                         "sheet then has no synth row")
    ap.add_argument("--json", type=Path, default=None, help="also write the JSON to this file")
    ap.add_argument("--compare", type=Path, nargs="+", default=[], metavar="JSON",
                    help="runs of earlier --json files, beside these (for the peak-memory ratio)")
    args = ap.parse_args()
    seconds = args.seconds or ([] if args.compare else [10.0])
    if any(s <= 0 for s in seconds):
        ap.error("bout lengths must be positive")
    runs = [run for path in args.compare for run in json.loads(path.read_text(encoding="utf-8"))["runs"]]
    runs += [measure(s, args) for s in seconds]
    result: dict = {"runs": runs}
    if len(runs) >= 2:
        short, long = min(runs, key=lambda r: r["bout_seconds"]), max(runs, key=lambda r: r["bout_seconds"])
        ratios = memory_ratios(short, long)
        marginal = marginal_cpu(short, long)
        result["peak_memory_ratio"] = {"longer_s": long["bout_seconds"], "shorter_s": short["bout_seconds"],
                                       "per_rule": ratios}
        result["marginal_cpu_s_per_bout_s"] = marginal
        print(f"\n== {long['bout_seconds']:g} s bout against {short['bout_seconds']:g} s "
              f"(x{long['bout_seconds'] / short['bout_seconds']:.1f} the length): peak memory, and the CPU s each "
              "further bout-second adds (the rest is a fixed cost per job)")
        for rule, ratio in ratios.items():
            print(f"  {rule:<28}{short['stages'][rule]['peak_rss_mib']:>8.0f} -> "
                  f"{long['stages'][rule]['peak_rss_mib']:>6.0f} MiB  x{ratio:.2f}   "
                  f"{marginal.get(rule, float('nan')):>8.2f} CPU s per bout-second")
        if "total_without_synth" in marginal:
            print(f"  {'total without synth':<50}{marginal['total_without_synth']:>8.2f} CPU s per bout-second")
    text = json.dumps(result, indent=2)
    print("\n" + text)
    if args.json:
        args.json.write_text(text + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
