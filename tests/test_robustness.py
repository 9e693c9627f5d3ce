"""Bad input under --keep-going: each bad bout fails alone with a clear message naming what and why, nothing
partial is left, the good bouts finish, and the dataset index lists the failures with their reasons."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from conftest import run_snakemake
from ringcap.cameras import Camera, Rig
from support import (synthetic_bout_row, tiny_rig, write_coco_keypoints_from_ground_truth, write_config,
                     write_sheet, write_tiny_bout)

pytestmark = pytest.mark.slow


def _write_json_calibration(path: Path, rig: Rig, edit) -> None:
    cams = [c.to_dict() for c in rig]
    edit(cams[1])
    path.write_text(json.dumps({"units": "m", "cameras": cams}))


def _keypoint_bout(root: Path, synthetic: Path, bout_id: str, **kwargs) -> dict[str, str]:
    files = write_coco_keypoints_from_ground_truth(synthetic, root / bout_id, **kwargs)
    row = synthetic_bout_row(synthetic, bout_id)
    row.update(source2d="keypoints", keypoints=f"{root / bout_id}/{{camera}}.json", keypoints_format="coco17",
               ground_truth="")
    assert set(files) == set(row["cameras"].split(","))
    return row


def test_bad_input_matrix(tmp_path, tiny_synthetic_bout):
    rig = tiny_rig()
    rows, expected = [], {}  # expected: bout -> (log of the failing rule, words the message must hold)

    rows.append(write_tiny_bout(tmp_path, "good", n_frames=12))
    rows.append(write_tiny_bout(tmp_path / "path with spaces", "spaced", n_frames=8))
    offset_ok = write_tiny_bout(tmp_path, "offset_ok", n_frames=12, frames_per_camera={"cam02": 9})
    offset_ok["frame_offsets"] = "cam02=3"
    rows.append(offset_ok)

    rows.append(write_tiny_bout(tmp_path, "missing_camera", n_frames=12))
    (tmp_path / "missing_camera" / "videos" / "cam02.mp4").unlink()
    expected["missing_camera"] = ("ingest", "bout 'missing_camera': camera 'cam02' video", "does not exist")

    rows.append(write_tiny_bout(tmp_path, "truncated", n_frames=12))
    video = tmp_path / "truncated" / "videos" / "cam01.mp4"
    video.write_bytes(video.read_bytes()[: video.stat().st_size // 2])
    expected["truncated"] = ("ingest", "bout 'truncated': camera 'cam01' video", "cannot be opened")

    for name, damage, words in (("corrupt_frames", slice(1 / 3, 7 / 12), "truncated or corrupt"),
                                ("damaged_header", slice(0, 1 / 3), "the container is damaged")):
        rows.append(write_tiny_bout(tmp_path, name, n_frames=30))
        video = tmp_path / name / "videos" / "cam02.mp4"
        data = bytearray(video.read_bytes())
        lo, hi = int(len(data) * damage.start), int(len(data) * damage.stop)
        data[lo:hi] = np.random.default_rng(0).integers(0, 255, hi - lo, dtype=np.uint8).tobytes() \
            if damage.start else b"\x00" * (hi - lo)
        video.write_bytes(bytes(data))
        expected[name] = ("ingest", f"bout {name!r}: camera 'cam02' video", words)

    for name, edit, words in (
        ("not_rotation", lambda c: c.update(R=(np.array(c["R"]) * [1.0, 1.0, 1.3]).tolist()), "R is not orthonormal"),
        ("reflection", lambda c: c.update(R=(np.array(c["R"]) * [1.0, 1.0, -1.0]).tolist()), "determinant -1"),
        ("nan_calibration", lambda c: c.update(t=[float("nan"), 0.0, 5.0]), "NaN"),
    ):
        row = write_tiny_bout(tmp_path, name, n_frames=12)
        _write_json_calibration(tmp_path / name / "calibration.json", rig, edit)
        row.update(calibration=str(tmp_path / name / "calibration.json"), calibration_format="opencv_json")
        rows.append(row)
        expected[name] = ("ingest", "camera 'cam02'", words)

    rows.append(write_tiny_bout(tmp_path, "frame_mismatch", n_frames=12, frames_per_camera={"cam02": 16}))
    expected["frame_mismatch"] = ("ingest", "bout 'frame_mismatch'", "frame counts disagree beyond the declared offsets")

    fps = write_tiny_bout(tmp_path, "fps_mismatch", n_frames=12)
    fps["fps"] = "25"
    rows.append(fps)
    expected["fps_mismatch"] = ("ingest", "bout 'fps_mismatch'", "runs at 30 fps but the sheet says 25")

    # 2D evidence: a boxer seen by one camera only, a camera with no detections, a malformed keypoint file.
    rows.append(_keypoint_bout(tmp_path, tiny_synthetic_bout, "one_camera_person", hide={"cam01": {1}, "cam02": {1}}))
    expected["one_camera_person"] = ("associate", "bout 'one_camera_person', camera set 'all'",
                                     "only 1 were seen by two or more cameras")
    rows.append(_keypoint_bout(tmp_path, tiny_synthetic_bout, "empty_camera", frames={"cam03": range(0)}))
    rows.append(_keypoint_bout(tmp_path, tiny_synthetic_bout, "bad_json"))
    (tmp_path / "bad_json" / "cam02.json").write_text('[{"image_id": 0, "keypoints": [1, 2]')
    expected["bad_json"] = ("import_keypoints", "bad_json/cam02.json", "")
    # A boxer that leaves two of three cameras for a stretch is bridged (EKF / splines), not an error.
    rows.append(_keypoint_bout(tmp_path, tiny_synthetic_bout, "brief_occlusion",
                               frames={"cam01": range(0, 20), "cam02": range(0, 20)}))

    write_sheet(tmp_path / "bouts.tsv", rows)
    write_config(tmp_path / "config.yaml", tmp_path / "bouts.tsv")
    proc = run_snakemake(tmp_path, "--keep-going", check=False)
    assert proc.returncode != 0

    results, logs = tmp_path / "results", tmp_path / "logs"
    ok_bouts = ["good", "spaced", "offset_ok", "empty_camera", "brief_occlusion"]
    for bout in ok_bouts:
        assert (results / "qa" / bout / "all" / "metrics.json").is_file(), f"{bout} did not finish"
    for bout, (rule, where, words) in expected.items():
        log_files = [logs / rule / f"{bout}.log", *sorted((logs / rule / bout).glob("*.log"))]
        text = "".join(p.read_text() for p in log_files if p.is_file())
        assert " ERROR " in text and where in text and words in text, f"{bout}: {text[-800:]}"
        # nothing partial: no output of the failed job, and no QA judgement of the bout. The 2D checks run upstream
        # of association (rule checks_2d) and finish on their own, so they alone may be there.
        qa_files = {p.name for p in (results / "qa" / bout).rglob("*") if p.is_file()}
        assert qa_files <= {"checks2d.json"}, f"{bout}: {sorted(qa_files)}"
        assert not list(results.rglob(f".*{bout}*.tmp*"))
    assert not list(results.rglob(".*.*")), "temporary files left behind"

    manifest = json.loads((results / "dataset" / "manifest.json").read_text())
    status = {e["bout"]: e for e in manifest["bouts"]}
    # They finish; QA judges them: the clean ones ok, the two with weak evidence warned about, naming why.
    for bout in ("good", "spaced", "offset_ok"):
        assert status[bout]["status"] == "ok", status[bout]
    assert status["empty_camera"]["status"] == "warn" and any(
        "cam03" in r for r in status["empty_camera"]["reasons"]), status["empty_camera"]
    assert status["brief_occlusion"]["status"] == "warn" and any(
        "filled" in r for r in status["brief_occlusion"]["reasons"]), status["brief_occlusion"]
    for bout, (rule, where, words) in expected.items():
        assert status[bout]["status"] == "failed" and status[bout]["reason"].startswith(rule) and words in \
            status[bout]["reason"], status[bout]
    page = (results / "dataset" / "index.html").read_text()
    assert page.count("class='failed'") == len(expected)
    print(f"robustness matrix: {len(expected)} bad bouts failed alone, {len(ok_bouts)} good or recoverable "
          f"bouts finished")

    one_cam = json.loads((results / "qa" / "brief_occlusion" / "all" / "metrics.json").read_text())
    assert one_cam["stages"]["triangulate"]["persons"] == 2


def test_duplicated_bout_id_and_unknown_camera_set_fail_before_any_job(tmp_path):
    row = write_tiny_bout(tmp_path, "b1", n_frames=4)
    write_sheet(tmp_path / "bouts.tsv", [row, dict(row)])
    write_config(tmp_path / "config.yaml", tmp_path / "bouts.tsv")
    proc = run_snakemake(tmp_path, "-n", check=False)
    assert proc.returncode != 0 and "row 2 (bout 'b1'), column 'bout_id': duplicated bout id 'b1'" in proc.stdout + proc.stderr
    write_sheet(tmp_path / "bouts.tsv", [dict(row, camera_sets="all,nope")])
    proc = run_snakemake(tmp_path, "-n", check=False)
    assert proc.returncode != 0 and "unknown camera set 'nope'" in proc.stdout + proc.stderr
