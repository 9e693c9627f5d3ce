"""The small workflow on a real SLURM cluster through Snakemake's executor plugin (envs/slurm-local.sh starts one)."""

import json
import re
import shutil
import subprocess

import pytest

from support import REPO, synthetic_bout_row, write_config, write_sheet, write_tiny_bout
from conftest import planned_jobs, run_snakemake


def _cluster_reason() -> str | None:
    if shutil.which("sinfo") is None:
        return "no SLURM client (sinfo) on this machine; run envs/slurm-local.sh as root to start a local cluster"
    proc = subprocess.run(["sinfo", "-h", "-o", "%T"], capture_output=True, text=True)
    if proc.returncode != 0 or not any(s in proc.stdout for s in ("idle", "mix", "alloc")):
        return f"no SLURM node answers ({proc.stderr.strip() or proc.stdout.strip()}); run envs/slurm-local.sh"
    return None


@pytest.mark.slow
@pytest.mark.skipif(_cluster_reason() is not None, reason=str(_cluster_reason()))
def test_workflow_runs_on_slurm(tmp_path, tiny_synthetic_bout):
    # A synthetic bout through every stage (2D from its ground truth, association, triangulation, fit, QA, export)
    # and a bout that only brings video (ingest and QA).
    rows = [synthetic_bout_row(tiny_synthetic_bout, "s1"), write_tiny_bout(tmp_path, "s2", n_frames=6)]
    write_sheet(tmp_path / "bouts.tsv", rows)
    write_config(tmp_path / "config.yaml", tmp_path / "bouts.tsv")
    planned = planned_jobs(tmp_path)
    assert {"ingest", "keypoints_from_ground_truth", "associate", "triangulate", "fit", "qa", "export"} <= set(planned)
    proc = run_snakemake(
        tmp_path, "--profile", str(REPO / "workflow" / "profiles" / "slurm"), "--jobs", "4",
        # Local-cluster quirks (no accounting database): see ../shared/notes/environment.md.
        "--slurm-no-account", "--slurm-init-seconds-before-status-checks", "1", "--slurm-status-command", "squeue",
    )
    # Every job but the local `all` went through sbatch.
    submitted = re.findall(r"Job \d+ has been submitted with SLURM jobid (\d+)", proc.stdout + proc.stderr)
    assert len(set(submitted)) == sum(planned.values()) - planned["all"], proc.stderr[-3000:]
    assert json.loads((tmp_path / "results" / "qa" / "s2" / "all" / "metrics.json").read_text()
                      )["stages"]["ingest"]["n_frames"] == 6
    s1 = json.loads((tmp_path / "results" / "qa" / "s1" / "all" / "metrics.json").read_text())["stages"]
    # (A 160x120 px bout: coarse; the fit must still not lose accuracy against the triangulation.)
    assert s1["triangulate"]["id_accuracy"] == 1.0 and s1["fit"]["mpjpe_mm"] <= s1["triangulate"]["mpjpe_mm"]
    index = json.loads((tmp_path / "results" / "dataset" / "manifest.json").read_text())
    # Both finished; QA may warn about the coarse 160x120 bout (its 3D error is ~14 cm), never fail it.
    status = {b["bout"]: b["status"] for b in index["bouts"]}
    assert set(status) == {"s1", "s2"} and status["s2"] == "ok" and status["s1"] in ("ok", "warn"), index["bouts"]
