"""Incremental reprocessing: a change re-runs exactly the jobs that depend on it (asserted on dry runs).

The two-bout workflow runs once per session (conftest), physics is added once per module; each test works on its own
copy of the finished directory (timestamps kept, so the copy is as up to date as the original)."""

import os
import shutil
from pathlib import Path

import pytest

from conftest import copy_run, planned_job_wildcards, planned_jobs, run_snakemake, write_two_bout_run
from support import synthetic_bout_row, write_sheet

pytestmark = pytest.mark.slow

# Physics (its costliest stage) on the two-camera set only: its jobs are in the run, and so is a camera set without.
PHYSICS = {"physics_camsets": ["pair"]}
TABLES = ("keypoints2d", "association", "joints3d", "smpl_fit", "physics", "gt_smpl", "gt_joints3d")


@pytest.fixture(scope="module")
def finished_template(tmp_path_factory, finished_two_bout_run, tiny_synthetic_bout):
    """The session's finished two-bout run with physics added on camera set pair (read-only: tests copy it)."""
    workdir = copy_run(finished_two_bout_run, tmp_path_factory.mktemp("incremental") / "run")
    rows = write_two_bout_run(workdir, tiny_synthetic_bout, **PHYSICS)
    run_snakemake(workdir)
    assert planned_jobs(workdir) == {}
    return workdir, rows


@pytest.fixture
def finished_run(finished_template, tmp_path):
    template, rows = finished_template
    return copy_run(template, tmp_path / "run"), [dict(r) for r in rows]


def _dataset_tables(kinds, pairs=("b1/all", "b1/pair", "b2/all", "b2/pair")):
    """Dataset table jobs: the kinds for every bout x camera set (physics: on the physics camera set only)."""
    return {f"{p}/{k}" for p in pairs for k in kinds if k != "physics" or p.endswith("/pair")}


def _planned(workdir: Path) -> tuple[dict[str, int], set[str]]:
    """Rule -> job count of a dry run, and the dataset table jobs in it as "bout/camset/table"."""
    jobs = planned_job_wildcards(workdir)
    tables = {f"{w['bout']}/{w['camset']}/{w['table']}" for w in jobs.get("dataset_table", [])}
    return {rule: len(w) for rule, w in jobs.items()}, tables


# From the triangulation on: what a change there re-runs (the floor and physics on the camera set physics runs on).
# The segment plan (a checkpoint) re-runs with the triangulation, so a dry run cannot list the segment jobs yet: the
# joins (rules fit and physics) wait for it.
FROM_TRIANGULATION = {"triangulate": 4, "segment_plan": 4, "fit_shape": 4, "ground": 2, "fit": 4, "physics": 2,
                      "qa": 4, "export": 4, "dataset_table": 10, "all": 1}
FROM_TRIANGULATION_TABLES = _dataset_tables(("joints3d", "smpl_fit", "physics"))


def test_changing_a_triangulation_parameter_reruns_triangulation_and_what_depends_on_it(finished_run,
                                                                                       tiny_synthetic_bout):
    workdir, rows = finished_run
    write_two_bout_run(workdir, tiny_synthetic_bout, **PHYSICS, triangulation={"reject_threshold_px": 12.0})
    assert _planned(workdir) == (FROM_TRIANGULATION, FROM_TRIANGULATION_TABLES)


def test_changing_the_association_parameter_reruns_from_association(finished_run, tiny_synthetic_bout):
    workdir, rows = finished_run
    write_two_bout_run(workdir, tiny_synthetic_bout, **PHYSICS, association={"max_step_m": 0.6})
    assert _planned(workdir) == ({"associate": 4, **FROM_TRIANGULATION, "dataset_table": 14},
                                 FROM_TRIANGULATION_TABLES | _dataset_tables(("association",)))


# The 2D checks (checks_2d, per bout x camera set) read the keypoints: they re-run from the 2D source on.
EVERY_JOB = {"ingest": 2, "keypoints_from_ground_truth": 6, "checks_2d": 4, "associate": 4, **FROM_TRIANGULATION,
             "dataset_table": 26}
FROM_2D = {k: n for k, n in EVERY_JOB.items() if k != "ingest"} | {"dataset_table": 18}
FROM_2D_TABLES = _dataset_tables(("keypoints2d", "association", "joints3d", "smpl_fit", "physics"))
EXPORT_AND_DATASET = {"export": 4, "dataset_table": 26, "all": 1}

# One edited module per stage, chosen among those the stage imports (and no earlier stage does), and what the edit
# re-runs: the stage's jobs and what depends on their outputs; the dataset tables as "bout/camset/table".
LIBRARY_EDITS = {
    "ingest/__init__.py": (EVERY_JOB, _dataset_tables(TABLES)),  # the manifest and calibration every job reads
    "source2d.py": (FROM_2D, FROM_2D_TABLES),  # the 2D source from the ground truth
    "associate/stage.py": ({"associate": 4, **FROM_TRIANGULATION, "dataset_table": 14},
                           FROM_TRIANGULATION_TABLES | _dataset_tables(("association",))),
    "triangulate/metrics.py": (FROM_TRIANGULATION, FROM_TRIANGULATION_TABLES),
    "fit/stage.py": ({"fit_shape": 4, "fit_segment": 4, "fit": 4, "physics_segment": 2, "physics": 2, "qa": 4,
                      "export": 4, "dataset_table": 6, "all": 1},  # one segment per bout x camera set
                     _dataset_tables(("smpl_fit", "physics"))),
    "ground/plane.py": ({"ground": 2, "physics_segment": 2, "physics": 2, "qa": 2, "export": 2, "dataset_table": 2,
                         "all": 1},
                        _dataset_tables(("physics",), pairs=("b1/pair", "b2/pair"))),
    "physics/io.py": ({"physics_segment": 2, "physics": 2, "qa": 2, "export": 2, "dataset_table": 2, "all": 1},
                      _dataset_tables(("physics",), pairs=("b1/pair", "b2/pair"))),
    "qa/report.py": ({"qa": 4, "all": 1}, set()),
    "qa/static/viewer.js": ({"qa": 4, "all": 1}, set()),  # the viewer the QA pages inline
    "export/usd.py": (EXPORT_AND_DATASET, _dataset_tables(TABLES)),  # the dataset tables are written by ringcap.export
    # Shared: io/keypoints2d.py is read by every stage from the 2D source on (not by the ingest, nor by the
    # dataset tables of the ground truth, which re-run nothing).
    "io/keypoints2d.py": (FROM_2D, FROM_2D_TABLES),
    # Imported by no stage: a training tool.
    "training/train_priors.py": ({}, set()),
}


@pytest.mark.parametrize("edited", list(LIBRARY_EDITS))
def test_editing_a_module_a_stage_imports_reruns_that_stage_and_what_depends_on_it(finished_run, monkeypatch,
                                                                                     edited):
    workdir, rows = finished_run
    import ringcap.provenance as provenance

    # Edit a copy of the library: point the code hash (in the Snakemake process) at a tree where one module differs.
    edited_root = workdir / "edited_src" / "ringcap"
    shutil.copytree(provenance.PACKAGE_ROOT, edited_root,
                    ignore=shutil.ignore_patterns("__pycache__", "assets"))
    path = edited_root / edited
    path.write_text(path.read_text() + ("\n// edit\n" if path.suffix == ".js" else "\n# edit\n"))
    sitecustom = workdir / "sitecustomize_dir"
    sitecustom.mkdir()
    (sitecustom / "sitecustomize.py").write_text(
        "import ringcap.provenance as p, pathlib\n"
        f"p.PACKAGE_ROOT = pathlib.Path({str(edited_root)!r})\n")
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(filter(None, [str(sitecustom), os.environ.get("PYTHONPATH")])))
    assert _planned(workdir) == LIBRARY_EDITS[edited]


def test_adding_a_bout_runs_only_that_bout(finished_run, tiny_synthetic_bout):
    workdir, rows = finished_run
    rows.append({**synthetic_bout_row(tiny_synthetic_bout, "b3"), "floor": "z=0"})
    write_sheet(workdir / "bouts.tsv", rows)
    jobs = planned_job_wildcards(workdir)
    assert {rule: len(w) for rule, w in jobs.items()} == {
        "ingest": 1, "keypoints_from_ground_truth": 3, "checks_2d": 2, "associate": 2, "triangulate": 2, "ground": 1,
        "segment_plan": 2, "fit_shape": 2, "fit": 2, "physics": 1, "qa": 2, "export": 2, "dataset_table": 13,
        "all": 1}  # the segment jobs: planned once the segment plan (a checkpoint) has run
    assert {w["bout"] for rule, ws in jobs.items() if rule != "all" for w in ws} == {"b3"}


def test_model_hash_follows_the_file_content_and_finds_shipped_models(tmp_path):
    import os

    from ringcap.provenance import model_hash

    model = tmp_path / "detector.onnx"
    model.write_bytes(b"weights v1")
    first = model_hash(str(model))
    model.write_bytes(b"weights v2")
    os.utime(model, ns=(1, 1))  # a new mtime as well: the hash is cached per (path, size, mtime)
    assert model_hash(str(model)) != first
    assert len(model_hash("ringcap_detector.onnx")) == 16  # a shipped asset by name
    assert model_hash("no_such_model.onnx") == "missing:no_such_model.onnx"
