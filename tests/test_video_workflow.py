"""A synthetic bout with source2d = video through the whole workflow: track -> pose2d -> associate -> triangulate
-> qa -> export, with the demo detector and pose model, and the video stages' metrics in the bout's QA."""

import json

import pytest

from conftest import run_snakemake
from support import synthetic_bout_row, write_config, write_sheet

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def video_bout(tmp_path_factory):
    """20 frames, 3 cameras at the demo resolution (the demo models are trained at 640x480)."""
    from ringcap.synth import SynthSettings, synthesize_bout

    out = tmp_path_factory.mktemp("synth") / "vid"
    synthesize_bout(SynthSettings("vid", seed=4747, seconds=20 / 30, fps=30, n_cameras=3), out)
    return out


def test_video_bout_runs_end_to_end_and_reports_tracking_and_pose_metrics(video_bout, tmp_path):
    row = {**synthetic_bout_row(video_bout, "vid"), "source2d": "video"}
    write_sheet(tmp_path / "bouts.tsv", [row])
    write_config(tmp_path / "config.yaml", tmp_path / "bouts.tsv",
                 tracking={"detector": {"threads": 1}}, pose2d={"threads": 1})
    run_snakemake(tmp_path)  # the default target: every QA page and the dataset export

    results = tmp_path / "results"
    for camera in ("cam01", "cam02", "cam03"):
        assert (results / "track" / "vid" / f"{camera}.parquet").is_file()
        assert (results / "keypoints2d" / "vid" / f"{camera}.parquet").is_file()
    metrics = json.loads((results / "qa" / "vid" / "all" / "metrics.json").read_text())
    stages = metrics["stages"]
    track, pose = stages["track"], stages["pose2d"]
    assert set(track["per_camera"]) == {"cam01", "cam02", "cam03"}
    # The demo detector misses a boxer mostly hidden behind the other, which bounds the worst camera's recall.
    assert track["idf1"] >= 0.7 and track["precision_worst"] >= 0.9 and track["id_switches_per_min"] >= 0, track
    assert 0.8 <= pose["pck05"] <= pose["pck10"] <= 1 and pose["pck10"] >= 0.85, pose  # on the tracker's boxes
    assert track["seconds"] > 0 and pose["seconds"] > 0  # from the track / pose2d rules' benchmark files
    assert stages["triangulate"]["persons"] == 2, stages["triangulate"]
    page = (results / "qa" / "vid" / "all" / "index.html").read_text()
    assert ">Tracks and 2D keypoints per camera</h2>" in page and "track ids 0, 1" in page
    assert (results / "dataset" / "joints3d" / "bout=vid" / "camset=all" / "part-0.parquet").is_file()
    manifest = json.loads((results / "dataset" / "manifest.json").read_text())
    # The bout finished; the index carries QA's verdict (a 20-frame bout may be warned about, never failed).
    assert [e["status"] for e in manifest["bouts"] if e["bout"] == "vid"] == [metrics["verdict"]["status"]]
    assert metrics["verdict"]["status"] in ("ok", "warn"), metrics["verdict"]
