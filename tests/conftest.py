import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))
SNAKEMAKE = str(Path(sys.executable).with_name("snakemake"))
os.environ.setdefault("MUJOCO_GL", "egl")


def run_snakemake(workdir: Path, *args: str, check: bool = True) -> subprocess.CompletedProcess:
    """Run the repository's workflow with ``workdir`` as its working directory."""
    cmd = [SNAKEMAKE, "--snakefile", str(REPO / "Snakefile"), "--directory", str(workdir),
           "--configfile", str(workdir / "config.yaml"), "--cores", "2", *args]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=1800)
    if check and proc.returncode != 0:
        raise AssertionError(f"snakemake failed ({proc.returncode}):\n{proc.stdout[-4000:]}\n{proc.stderr[-6000:]}")
    return proc


@pytest.fixture
def snakemake_run():
    return run_snakemake


REALDATA = REPO.parent / "shared" / "realdata"


@pytest.fixture(scope="session")
def tiny_synthetic_bout(tmp_path_factory) -> Path:
    """One short synthetic bout (3 cameras, 160x120, 1.5 s), synthesised once per test session; treat as read-only."""
    from ringcap.synth import SynthSettings, synthesize_bout

    out = tmp_path_factory.mktemp("synth") / "tiny"
    synthesize_bout(SynthSettings(bout_id="tiny", seed=7, seconds=1.5, fps=30, n_cameras=3, width=160, height=120),
                    out)
    return out


TWO_BOUT_CAMERA_SETS = {"all": [], "pair": ["cam01", "cam02"]}


def write_two_bout_run(workdir: Path, bout_dir: Path, **sections) -> list[dict[str, str]]:
    """Sheet and config of the two-bout workflow (the tiny synthetic bout as b1 and b2, camera sets all and pair;
    physics off unless ``sections`` sets physics_camsets) in ``workdir``; returns the sheet rows. The config names
    the sheet by a relative path, so that a copy of the directory (:func:`copy_run`) is a run of its own."""
    from support import synthetic_bout_row, write_config, write_sheet

    workdir.mkdir(parents=True, exist_ok=True)
    rows = [synthetic_bout_row(bout_dir, b) for b in ("b1", "b2")]  # (with the synthetic floor, z = 0)
    write_sheet(workdir / "bouts.tsv", rows)
    write_config(workdir / "config.yaml", Path("bouts.tsv"), camera_sets=TWO_BOUT_CAMERA_SETS, **sections)
    return rows


def copy_run(source: Path, target: Path) -> Path:
    """A copy of a workflow directory with its timestamps, as up to date for Snakemake as the original."""
    shutil.copytree(source, target, symlinks=True, copy_function=shutil.copy2)
    return target


@pytest.fixture(scope="session")
def finished_two_bout_run(tmp_path_factory, tiny_synthetic_bout) -> Path:
    """The two-bout workflow run to the end, once per session (tests/test_resume.py's reference, the start of
    tests/test_incremental.py's); read-only: copy it (:func:`copy_run`)."""
    workdir = tmp_path_factory.mktemp("two_bout_run")
    write_two_bout_run(workdir, tiny_synthetic_bout)
    run_snakemake(workdir)
    return workdir


def planned_job_wildcards(workdir: Path) -> dict[str, list[dict[str, str]]]:
    """Rule -> the wildcards of each of its jobs in a dry run ({} when nothing is to be done)."""
    out = run_snakemake(workdir, "-n").stdout
    jobs: dict[str, list[dict[str, str]]] = {}
    for rule, body in re.findall(r"^(?:local)?(?:rule|checkpoint) (\w+):\n((?:[ \t]+.*\n?)*)", out, re.M):
        found = re.search(r"^\s+wildcards: (.*)$", body, re.M)
        pairs = (item.split("=", 1) for item in found.group(1).split(", ")) if found else ()
        jobs.setdefault(rule, []).append(dict(pairs))
    return jobs


def planned_jobs(workdir: Path) -> dict[str, int]:
    """Rule -> job count of a dry run ({} when nothing is to be done)."""
    out = run_snakemake(workdir, "-n").stdout
    if "Nothing to be done" in out:
        return {}
    table = out.split("Job stats:", 1)[1].split("Reasons:", 1)[0]
    return {r: int(n) for r, n in re.findall(r"^(\w+)\s+(\d+)$", table, re.M) if r != "total"}
