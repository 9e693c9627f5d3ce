"""Determinism and crash recovery: two runs give byte-identical Parquet; a run killed with SIGKILL mid-way resumes
(--rerun-incomplete) to outputs identical to an uninterrupted run's."""

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from conftest import REPO, SNAKEMAKE, run_snakemake, write_two_bout_run

pytestmark = pytest.mark.slow


def _parquet_bytes(workdir: Path) -> dict[str, bytes]:
    return {p.relative_to(workdir).as_posix(): p.read_bytes() for p in sorted((workdir / "results").rglob("*.parquet"))}


def test_two_runs_byte_identical_and_sigkill_resume(tmp_path, finished_two_bout_run, tiny_synthetic_bout):
    # The uninterrupted run: the session's two-bout run (conftest), shared with tests/test_incremental.py.
    reference = _parquet_bytes(finished_two_bout_run)
    kinds = {k.split("/")[1] for k in reference}
    assert {"keypoints2d", "associate", "triangulate"} <= kinds

    second = tmp_path / "second"
    write_two_bout_run(second, tiny_synthetic_bout)
    cmd = [SNAKEMAKE, "--snakefile", str(REPO / "Snakefile"), "--directory", str(second),
           "--configfile", str(second / "config.yaml"), "--cores", "1"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.time() + 300
    # Kill the whole process group (Snakemake and its running job) once the 3D stages have started.
    while time.time() < deadline and not list((second / "logs").glob("associate/*/*.log")):
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not (second / "results" / "qa" / "b2" / "pair" / "metrics.json").exists(), "the run finished before the kill"
    run_snakemake(second, "--unlock")
    run_snakemake(second, "--rerun-incomplete")
    assert _parquet_bytes(second) == reference
