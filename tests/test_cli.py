"""The `ringcap` command: validate, inspect, import-keypoints, synth."""

import subprocess
import sys
from pathlib import Path

import pytest

from support import REPO, tiny_rig, write_coco_keypoints_from_ground_truth
from ringcap.cli import main
from ringcap.io.calibration import write_calibration


def test_validate_default_config(capsys, monkeypatch):
    monkeypatch.chdir(REPO)
    assert main(["validate"]) == 0
    assert "valid; 3 bouts, 6 bout x camera set pairs" in capsys.readouterr().out


def test_validate_reports_bad_sheet(tmp_path, capsys):
    (tmp_path / "bouts.tsv").write_text("bout_id\tcameras\tcalibration\tfps\nb1\tcam01,cam02\tc.toml\tfast\n")
    (tmp_path / "config.yaml").write_text(f"bouts: {tmp_path / 'bouts.tsv'}\ncamera_sets: {{all: []}}\n")
    assert main(["validate", "--config", str(tmp_path / "config.yaml")]) == 2
    assert "row 1 (bout 'b1'), column 'fps'" in capsys.readouterr().err


def test_inspect_calibration_and_table(tmp_path, capsys, tiny_synthetic_bout):
    write_calibration(tiny_rig(), tmp_path / "rig.toml", "toml")
    assert main(["inspect", str(tmp_path / "rig.toml")]) == 0
    out = capsys.readouterr().out
    assert "cam01" in out and "160x120 px" in out
    files = write_coco_keypoints_from_ground_truth(tiny_synthetic_bout, tmp_path / "kp")
    assert main(["import-keypoints", str(files["cam01"]), "--camera", "cam01", "--format", "coco17",
                 "--out", str(tmp_path / "cam01.parquet")]) == 0
    assert main(["inspect", str(tmp_path / "cam01.parquet")]) == 0
    out = capsys.readouterr().out
    assert '"kind": "keypoints2d"' in out and "x_px" in out


@pytest.mark.slow
def test_synth_command_writes_a_bout(tmp_path):
    exe = Path(sys.executable).with_name("ringcap")
    proc = subprocess.run([str(exe), "synth", "--out", str(tmp_path / "b"), "--seconds", "0.5", "--cameras", "2",
                           "--width", "96", "--height", "72", "--seed", "3"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in (tmp_path / "b" / "videos").iterdir()) == ["cam01.mp4", "cam02.mp4"]
    assert (tmp_path / "b" / "ground_truth" / "keypoints2d.parquet").is_file()


@pytest.mark.slow
def test_synth_command_adds_a_referee_and_people_outside(tmp_path):
    import pyarrow.parquet as pq

    exe = Path(sys.executable).with_name("ringcap")
    proc = subprocess.run([str(exe), "synth", "--out", str(tmp_path / "b"), "--seconds", "0.5", "--cameras", "2",
                           "--width", "96", "--height", "72", "--seed", "3", "--referee", "--n-outside", "2"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    roles = pq.read_table(tmp_path / "b" / "ground_truth" / "joints3d.parquet").column("role").to_pylist()
    assert sorted(set(roles)) == ["boxer", "other", "referee"]
