"""Scale of the workflow: DAG build time of many bouts x 3 camera sets (dry run), and the per-job overhead of a
real run (wall time not spent inside jobs, per job). Prints figures; not a test.

    .venv/bin/python tests/benchmarks/bench_dag.py [--bouts 40] [--repeats 1] [--run-bouts 1]

The defaults keep ``make bench`` short; the scale figure is ``--bouts 500 --repeats 3 --run-bouts 5``.
"""

from __future__ import annotations

import argparse
import csv
import re
import statistics
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tests"))

from conftest import run_snakemake  # noqa: E402
from support import write_config, write_sheet, write_tiny_bout  # noqa: E402


def dag_build_seconds(workdir: Path, n_bouts: int, repeats: int) -> tuple[float, int]:
    rows = []
    for i in range(n_bouts):
        base = f"/data/bouts/b{i:04d}"  # need not exist: a dry run only plans
        rows.append({"bout_id": f"b{i:04d}", "source2d": "keypoints", "cameras": "cam01,cam02,cam03,cam04",
                     "keypoints": f"{base}/{{camera}}", "keypoints_format": "openpose",
                     "calibration": f"{base}/calibration.toml", "fps": "50", "n_boxers": "2", "camera_sets": ""})
    write_sheet(workdir / "bouts.tsv", rows)
    write_config(workdir / "config.yaml", workdir / "bouts.tsv",
                 camera_sets={"all": [], "front": ["cam01", "cam02"], "back": ["cam03", "cam04"]})
    times, jobs = [], 0
    for _ in range(repeats):
        start = time.perf_counter()
        out = run_snakemake(workdir, "-n", "--quiet", "rules").stdout
        times.append(time.perf_counter() - start)
        jobs = int(re.search(r"^total\s+(\d+)", out, re.M).group(1))
    return statistics.median(times), jobs


def per_job_overhead(workdir: Path, n_bouts: int) -> tuple[float, int]:
    rows = [write_tiny_bout(workdir, f"t{i}", n_frames=6) for i in range(n_bouts)]
    write_sheet(workdir / "bouts.tsv", rows)
    write_config(workdir / "config.yaml", workdir / "bouts.tsv")
    start = time.perf_counter()
    run_snakemake(workdir, "--cores", "1")
    wall = time.perf_counter() - start
    inside = 0.0
    files = list((workdir / "benchmarks").rglob("*.tsv"))
    for f in files:
        with open(f, newline="") as fh:
            inside += float(next(csv.DictReader(fh, delimiter="\t"))["s"])
    return (wall - inside) / len(files), len(files)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bouts", type=int, default=40, help="bouts of the dry run")
    parser.add_argument("--repeats", type=int, default=1, help="dry runs (the median is printed)")
    parser.add_argument("--run-bouts", type=int, default=1, help="tiny bouts of the real run")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        seconds, jobs = dag_build_seconds(Path(tmp), args.bouts, args.repeats)
    print(f"DAG of {args.bouts} bouts x 3 camera sets: {jobs} jobs planned in {seconds:.1f} s "
          f"(median of {args.repeats} dry runs; {1e3 * seconds / jobs:.2f} ms per job)")
    with tempfile.TemporaryDirectory() as tmp:
        overhead, n = per_job_overhead(Path(tmp), args.run_bouts)
    print(f"per-job overhead of a local run (wall time outside the jobs, per job): {overhead:.2f} s over {n} jobs")


if __name__ == "__main__":
    main()
