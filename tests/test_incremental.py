"""Incremental reprocessing: a change re-runs exactly the jobs that depend on it (asserted on dry runs)."""

import re
from pathlib import Path

import pytest

from conftest import planned_jobs, run_snakemake
from support import synthetic_bout_row, write_config, write_sheet

pytestmark = pytest.mark.slow


@pytest.fixture
def finished_run(tmp_path, tiny_synthetic_bout):
    rows = [synthetic_bout_row(tiny_synthetic_bout, "b1"), synthetic_bout_row(tiny_synthetic_bout, "b2")]
    write_sheet(tmp_path / "bouts.tsv", rows)
    write_config(tmp_path / "config.yaml", tmp_path / "bouts.tsv", camera_sets={"all": [], "pair": ["cam01", "cam02"]})
    run_snakemake(tmp_path)
    assert planned_jobs(tmp_path) == {}
    return tmp_path, rows


def test_changing_a_triangulation_parameter_reruns_triangulation_and_what_depends_on_it(finished_run):
    workdir, rows = finished_run
    write_config(workdir / "config.yaml", workdir / "bouts.tsv", camera_sets={"all": [], "pair": ["cam01", "cam02"]},
                 triangulation={"reject_threshold_px": 12.0})
    assert planned_jobs(workdir) == {"triangulate": 4, "fit": 4, "qa": 4, "export": 4, "all": 1}


def test_changing_the_association_parameter_reruns_from_association(finished_run):
    workdir, rows = finished_run
    write_config(workdir / "config.yaml", workdir / "bouts.tsv", camera_sets={"all": [], "pair": ["cam01", "cam02"]},
                 association={"max_step_m": 0.6})
    assert planned_jobs(workdir) == {"associate": 4, "triangulate": 4, "fit": 4, "qa": 4, "export": 4, "all": 1}


def test_changing_a_stage_s_library_code_reruns_that_stage_only(finished_run, monkeypatch):
    workdir, rows = finished_run
    import ringcap.provenance as provenance

    # Edit a copy of the library: point the code hash at a package tree whose triangulation code differs.
    src = Path(provenance.__file__).parent
    edited = workdir / "edited_src" / "ringcap"
    import shutil

    shutil.copytree(src, edited, ignore=shutil.ignore_patterns("__pycache__", "assets"))
    (edited / "triangulate" / "stage.py").write_text((edited / "triangulate" / "stage.py").read_text() + "\n# edit\n")
    sitecustom = workdir / "sitecustomize_dir"
    sitecustom.mkdir()
    (sitecustom / "sitecustomize.py").write_text(
        "import ringcap.provenance as p, pathlib\n"
        f"p.PACKAGE_ROOT = pathlib.Path({str(edited)!r})\n")
    monkeypatch.setenv("PYTHONPATH", str(sitecustom))
    assert planned_jobs(workdir) == {"triangulate": 4, "fit": 4, "qa": 4, "export": 4, "all": 1}


def test_adding_a_bout_runs_only_that_bout(finished_run, tiny_synthetic_bout):
    workdir, rows = finished_run
    rows.append(synthetic_bout_row(tiny_synthetic_bout, "b3"))
    write_sheet(workdir / "bouts.tsv", rows)
    out = run_snakemake(workdir, "-n").stdout
    assert planned_jobs(workdir) == {"ingest": 1, "keypoints_from_ground_truth": 3, "associate": 2,
                                     "triangulate": 2, "fit": 2, "qa": 2, "export": 2, "all": 1}
    outputs = " ".join(re.findall(r"^\s+output: (.*)$", out, re.M))
    assert "b3" in outputs and "b1" not in outputs and "b2" not in outputs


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
