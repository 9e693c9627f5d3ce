"""2D keypoint tables (Parquet schema, round trip) and JSON import (OpenPose BODY_25 / BODY_25B / COCO-18, COCO-17)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from ringcap.errors import StageError
from ringcap.io.feet2d import read_camera_set_feet, read_feet2d, write_feet2d
from ringcap.io.keypoint_json import (import_camera_keypoints_with_feet, read_coco_keypoints_json, read_openpose_dir,
                                      read_openpose_dir_with_feet)
from ringcap.io.keypoints2d import Keypoints2D, read_keypoints2d, write_keypoints2d
from ringcap.io.parquet import read_metadata
from ringcap.io.tables import FOOT6, validate_table
from ringcap.joints import COCO17

REALDATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "realdata" / "pose2sim-demo-multiperson"

# Layouts as OpenPose documents them (output_format docs), by name, so the index tables are checked independently.
BODY_25_NAMES = ["Nose", "Neck", "RShoulder", "RElbow", "RWrist", "LShoulder", "LElbow", "LWrist", "MidHip", "RHip",
                 "RKnee", "RAnkle", "LHip", "LKnee", "LAnkle", "REye", "LEye", "REar", "LEar", "LBigToe",
                 "LSmallToe", "LHeel", "RBigToe", "RSmallToe", "RHeel"]
COCO_18_NAMES = ["Nose", "Neck", "RShoulder", "RElbow", "RWrist", "LShoulder", "LElbow", "LWrist", "RHip", "RKnee",
                 "RAnkle", "LHip", "LKnee", "LAnkle", "REye", "LEye", "REar", "LEar"]
BODY_25B_NAMES = ["Nose", "LEye", "REye", "LEar", "REar", "LShoulder", "RShoulder", "LElbow", "RElbow", "LWrist",
                  "RWrist", "LHip", "RHip", "LKnee", "RKnee", "LAnkle", "RAnkle", "UpperNeck", "HeadTop", "LBigToe",
                  "LSmallToe", "LHeel", "RBigToe", "RSmallToe", "RHeel"]


def _coco_name(openpose_name: str) -> str:
    side = {"L": "left_", "R": "right_"}[openpose_name[0]] if openpose_name[0] in "LR" and openpose_name[1].isupper() \
        else ""
    return side + (openpose_name[1:] if side else openpose_name).lower()


# An upright stick figure in COCO17 order, px (x right, y down), about 400 px tall.
FIGURE = {"nose": (300, 100), "left_eye": (310, 92), "right_eye": (290, 92), "left_ear": (322, 98),
          "right_ear": (278, 98), "left_shoulder": (340, 150), "right_shoulder": (260, 150),
          "left_elbow": (355, 215), "right_elbow": (245, 215), "left_wrist": (360, 275), "right_wrist": (240, 275),
          "left_hip": (325, 290), "right_hip": (275, 290), "left_knee": (330, 390), "right_knee": (270, 390),
          "left_ankle": (332, 490), "right_ankle": (268, 490)}


def _openpose_person(names: list[str], conf_of: dict[str, float] | None = None) -> list[float]:
    flat: list[float] = []
    for i, name in enumerate(names):
        coco = _coco_name(name)
        x, y = FIGURE.get(coco, (300 + i, 300 + i))  # non-COCO joints: somewhere harmless
        c = (conf_of or {}).get(coco, 0.5 + 0.01 * i)
        flat += [float(x), float(y), c]
    return flat


def _write_openpose(directory: Path, names: list[str], n_frames: int = 3, prefix: str = "cam01") -> None:
    directory.mkdir(parents=True, exist_ok=True)
    for f in range(n_frames):
        person = {"person_id": [-1], "pose_keypoints_2d": _openpose_person(names)}
        empty_joints = _openpose_person(names)
        empty_joints[BODY_25_NAMES.index("Nose") * 3: BODY_25_NAMES.index("Nose") * 3 + 3] = [0.0, 0.0, 0.0]
        (directory / f"{prefix}.{f + 10:04d}.json").write_text(json.dumps(
            {"version": 1.3, "people": [person, {"person_id": [-1], "pose_keypoints_2d": empty_joints}]}))


@pytest.mark.parametrize("names, layout", [(BODY_25_NAMES, "BODY_25"), (COCO_18_NAMES, "COCO_18"),
                                           (BODY_25B_NAMES, "BODY_25B")])
def test_openpose_layouts_map_to_coco17_by_name(tmp_path: Path, names: list[str], layout: str) -> None:
    _write_openpose(tmp_path, names)
    expected_xy = np.array([FIGURE[n] for n in COCO17], dtype=np.float32)
    expected_conf = np.array([0.5 + 0.01 * names.index(next(o for o in names if _coco_name(o) == n))
                              for n in COCO17], dtype=np.float32)
    for chosen in ("auto", layout):  # auto-detection must pick the same table as the explicit layout
        kp = read_openpose_dir(tmp_path, "cam01", layout=chosen)
        assert len(kp) == 6 and kp.frames.tolist() == [10, 11, 12]  # frame from the numeric suffix
        assert (kp.camera == "cam01").all() and (kp.track_id == -1).all()
        first = kp.select(np.arange(0, 6, 2))
        np.testing.assert_allclose(first.xy, np.broadcast_to(expected_xy, first.xy.shape))
        np.testing.assert_allclose(first.confidence[0], expected_conf, atol=1e-6)
        second = kp.select(np.arange(1, 6, 2))  # its nose was written as (0, 0, 0): missing
        assert np.isnan(second.xy[:, 0]).all() and (second.confidence[:, 0] == 0).all()
        # box: extent of the present keypoints
        np.testing.assert_allclose(first.box[0], [240, 92, 360, 490])


# FOOT6 by OpenPose name (both BODY_25 and BODY_25B name their feet so).
FOOT6_OPENPOSE = {"left_big_toe": "LBigToe", "left_small_toe": "LSmallToe", "left_heel": "LHeel",
                  "right_big_toe": "RBigToe", "right_small_toe": "RSmallToe", "right_heel": "RHeel"}


@pytest.mark.parametrize("names, layout", [(BODY_25_NAMES, "BODY_25"), (BODY_25B_NAMES, "BODY_25B")])
def test_openpose_feet_are_kept_in_foot6_order_row_for_row(tmp_path: Path, names: list[str], layout: str) -> None:
    """Each foot keypoint lands in its FOOT6 column, found by its OpenPose name; the feet's rows are the body's."""
    _write_openpose(tmp_path, names)
    # _openpose_person puts a non-COCO joint at index i at (300 + i, 300 + i) px with confidence 0.5 + 0.01 i.
    index = [names.index(FOOT6_OPENPOSE[name]) for name in FOOT6]
    for chosen in ("auto", layout):
        kp, feet = read_openpose_dir_with_feet(tmp_path, "cam01", layout=chosen)
        assert len(feet) == len(kp) == 6
        np.testing.assert_array_equal(feet.frame, kp.frame)
        np.testing.assert_array_equal(feet.camera, kp.camera)
        np.testing.assert_array_equal(feet.track_id, kp.track_id)
        expected = 300.0 + np.array(index, dtype=np.float32)
        np.testing.assert_allclose(feet.xy[..., 0], np.broadcast_to(expected, (6, 6)))
        np.testing.assert_allclose(feet.xy[..., 1], np.broadcast_to(expected, (6, 6)))
        np.testing.assert_allclose(feet.confidence, np.broadcast_to(0.5 + 0.01 * np.array(index), (6, 6)), atol=1e-6)


def test_a_missing_foot_keypoint_is_nan_and_sources_without_feet_give_missing_rows(tmp_path: Path) -> None:
    people = []
    for drop in (None, "LHeel"):
        flat = _openpose_person(BODY_25B_NAMES)
        if drop:
            i = BODY_25B_NAMES.index(drop)
            flat[3 * i: 3 * i + 3] = [0.0, 0.0, 0.0]
        people.append({"person_id": [-1], "pose_keypoints_2d": flat})
    (tmp_path / "b25b").mkdir()
    (tmp_path / "b25b" / "cam01.0003.json").write_text(json.dumps({"people": people}))
    kp, feet = import_camera_keypoints_with_feet(tmp_path / "b25b", "openpose", "cam01", frame_offset=5)
    assert kp.frame.tolist() == feet.frame.tolist() == [8, 8]  # the offset moves the feet too
    heel = FOOT6.index("left_heel")
    assert np.isnan(feet.xy[1, heel]).all() and feet.confidence[1, heel] == 0
    assert np.isfinite(feet.xy[0]).all() and np.isfinite(np.delete(feet.xy[1], heel, axis=0)).all()
    # COCO-18 OpenPose and COCO-17 JSON carry no feet: same rows, every foot keypoint missing.
    _write_openpose(tmp_path / "coco18", COCO_18_NAMES)
    kp, feet = import_camera_keypoints_with_feet(tmp_path / "coco18", "openpose", "cam01")
    assert len(feet) == len(kp) == 6 and np.isnan(feet.xy).all() and not feet.any_present
    kps = np.array([[*FIGURE[n], 0.9] for n in COCO17])
    (tmp_path / "res.json").write_text(json.dumps([{"image_id": 5, "keypoints": kps.ravel().tolist()}]))
    kp, feet = import_camera_keypoints_with_feet(tmp_path / "res.json", "coco17", "camA")
    assert feet.frame.tolist() == kp.frame.tolist() == [5] and not feet.any_present


def test_feet2d_round_trip_through_its_table_contract(tmp_path: Path) -> None:
    _write_openpose(tmp_path / "op", BODY_25_NAMES)
    kp, feet = read_openpose_dir_with_feet(tmp_path / "op", "cam01")
    path = tmp_path / "feet.parquet"
    write_feet2d(feet, path, {"bout": "b01", "camera": "cam01", "fps": 60.0, "source": "imported",
                              "config_hash": "0" * 16})
    validate_table(path)  # the registry's feet2d contract: columns, foot_names, required metadata
    assert read_metadata(path)["foot_names"] == list(FOOT6)
    back = read_feet2d(path)
    for name in ("frame", "camera", "track_id", "xy", "confidence"):
        np.testing.assert_array_equal(getattr(back, name), getattr(feet, name))
    both = read_camera_set_feet([path, path])
    assert len(both) == 2 * len(feet)
    write_keypoints2d(kp, tmp_path / "kp.parquet")
    with pytest.raises(StageError, match=r"kp\.parquet.*keypoints2d"):  # a body table is no foot table
        read_feet2d(tmp_path / "kp.parquet")


def test_openpose_track_ids_trusted_only_when_unique(tmp_path: Path) -> None:
    for f in range(2):
        people = [{"person_id": [pid], "pose_keypoints_2d": _openpose_person(BODY_25_NAMES)} for pid in (4, 7)]
        (tmp_path / f"v_{f:012d}_keypoints.json").write_text(json.dumps({"people": people}))
    assert read_openpose_dir(tmp_path, "c").track_id.tolist() == [4, 7, 4, 7]
    people = [{"person_id": 3, "pose_keypoints_2d": _openpose_person(BODY_25_NAMES)}] * 2
    (tmp_path / "v_000000000002_keypoints.json").write_text(json.dumps({"people": people}))
    assert (read_openpose_dir(tmp_path, "c").track_id == -1).all()  # duplicate id in frame 2: ids not trusted


@pytest.mark.parametrize("content, needle", [
    ("{not json", "bad JSON"),
    (json.dumps({"version": 1.3}), "people"),
    (json.dumps({"people": [{"person_id": -1}]}), "pose_keypoints_2d"),
    (json.dumps({"people": [{"pose_keypoints_2d": [1.0, 2.0, 0.5] * 20}]}), "20 keypoints"),
    (json.dumps({"people": [{"pose_keypoints_2d": [1.0, 2.0] * 25}]}), "multiple of 3"),
])
def test_malformed_openpose_names_file_and_cause(tmp_path: Path, content: str, needle: str) -> None:
    _write_openpose(tmp_path, BODY_25_NAMES, n_frames=1)
    bad = tmp_path / "cam01.0099.json"
    bad.write_text(content)
    with pytest.raises(StageError) as info:
        read_openpose_dir(tmp_path, "cam01")
    assert "cam01.0099.json" in str(info.value) and needle in str(info.value)


def test_coco_results_and_annotations(tmp_path: Path) -> None:
    kps = np.array([[*FIGURE[n], 0.9] for n in COCO17])
    results = [{"image_id": 5, "category_id": 1, "keypoints": kps.ravel().tolist(), "score": 0.8, "track_id": 3},
               {"image_id": 6, "frame": 2, "keypoints": kps.ravel().tolist(), "score": 0.8}]
    (tmp_path / "res.json").write_text(json.dumps(results))
    kp = read_coco_keypoints_json(tmp_path / "res.json", "camA")
    assert kp.frame.tolist() == [5, 2] and kp.track_id.tolist() == [3, -1]
    np.testing.assert_allclose(kp.confidence, 0.9, atol=1e-6)
    np.testing.assert_allclose(kp.xy[0], [FIGURE[n] for n in COCO17])

    vis = kps.copy()
    vis[:, 2] = 2
    vis[3] = 0  # left_ear not labelled
    ann = {"images": [{"id": 11, "file_name": "frames/000042.jpg"}, {"id": 12, "frame_id": 7}],
           "annotations": [{"image_id": 11, "keypoints": vis.ravel().tolist(), "bbox": [10, 20, 100, 200]},
                           {"image_id": 12, "keypoints": vis.ravel().tolist(), "track_id": 1}]}
    (tmp_path / "ann.json").write_text(json.dumps(ann))
    kp = read_coco_keypoints_json(tmp_path / "ann.json", "camA")
    assert kp.frame.tolist() == [42, 7] and kp.track_id.tolist() == [-1, 1]
    assert np.isnan(kp.xy[:, 3]).all() and (kp.confidence[:, 3] == 0).all() and (kp.confidence[:, 0] == 1).all()
    np.testing.assert_allclose(kp.box[0], [10, 20, 110, 220])
    np.testing.assert_allclose(kp.box[1], [240, 92, 360, 490])

    ann["annotations"][0]["keypoints"] = vis.ravel().tolist()[:-3]
    (tmp_path / "bad.json").write_text(json.dumps(ann))
    with pytest.raises(StageError, match=r"bad\.json.*16 keypoints"):
        read_coco_keypoints_json(tmp_path / "bad.json", "camA")
    (tmp_path / "bad2.json").write_text(json.dumps({"images": []}))
    with pytest.raises(StageError, match=r"bad2\.json.*annotations"):
        read_coco_keypoints_json(tmp_path / "bad2.json", "camA")


def _random_keypoints(n: int, seed: int = 0) -> Keypoints2D:
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0, 1920, (n, 17, 2)).astype(np.float32)
    xy[rng.random((n, 17)) < 0.2] = np.nan
    conf = np.where(np.isnan(xy[..., 0]), 0, rng.random((n, 17))).astype(np.float32)
    return Keypoints2D(frame=rng.integers(0, 100, n), camera=rng.choice(["cam01", "cam02", "c3"], n),
                       track_id=rng.integers(-1, 5, n), xy=xy, confidence=conf,
                       box=rng.uniform(0, 1000, (n, 4)).astype(np.float32))


def test_schema_round_trip(tmp_path: Path) -> None:
    kp = _random_keypoints(50)
    path = tmp_path / "kp.parquet"
    write_keypoints2d(kp, path, {"bout": "b01", "fps": 60})
    schema = pq.read_schema(path)
    assert schema.field("frame").type == pa.int32() and schema.field("track_id").type == pa.int32()
    assert schema.field("camera").type.value_type == pa.string()
    for name in ("x_px", "y_px", "confidence"):
        assert schema.field(name).type == pa.list_(pa.float32(), 17)
    for name in ("box_x0_px", "box_y0_px", "box_x1_px", "box_y1_px"):
        assert schema.field(name).type == pa.float32()
    meta = read_metadata(path)
    assert meta["kind"] == "keypoints2d" and meta["bout"] == "b01" and tuple(meta["joint_names"]) == COCO17
    back = read_keypoints2d(path)
    for name in ("frame", "camera", "track_id", "xy", "confidence", "box"):
        np.testing.assert_array_equal(getattr(back, name), getattr(kp, name))  # NaN == NaN here
    # plain (not dictionary-encoded) camera strings are accepted too
    table = kp.to_table()
    plain = table.set_column(1, "camera", table.column("camera").cast(pa.string()))
    np.testing.assert_array_equal(Keypoints2D.from_table(plain).camera, kp.camera)
    empty = Keypoints2D.from_table(Keypoints2D.empty().to_table())
    assert len(empty) == 0 and empty.xy.shape == (0, 17, 2)


def test_container_selection_and_validation() -> None:
    kp = _random_keypoints(30, seed=1)
    sub = kp.for_camera("cam02")
    assert len(sub) == int((kp.camera == "cam02").sum()) and set(sub.camera) == {"cam02"}
    assert len(Keypoints2D.concat([kp.for_camera(c) for c in kp.cameras])) == len(kp)
    assert not kp.xy.flags.writeable
    with pytest.raises(ValueError, match="xy"):
        Keypoints2D(kp.frame, kp.camera, kp.track_id, kp.xy[:, :10], kp.confidence, kp.box)


def test_read_keypoints2d_rejects_other_tables(tmp_path: Path) -> None:
    pq.write_table(pa.table({"frame": [1]}), tmp_path / "x.parquet")
    with pytest.raises(StageError, match=r"x\.parquet.*lacks columns"):
        read_keypoints2d(tmp_path / "x.parquet")


@pytest.mark.realdata
def test_real_pose2sim_openpose_dir() -> None:
    directory = REALDATA / "pose_openpose_body25" / "cam01_json"
    if not directory.is_dir():
        pytest.skip(f"real data absent: {directory} (../shared/realdata is not checked out)")
    kp = read_openpose_dir(directory, "cam01")
    assert kp.frames.tolist() == list(range(100))
    # The files are labelled BODY_25 but hold BODY_25B order; auto-detection must find eyes next to the nose.
    ok = (kp.confidence[:, [0, 1, 2]] > 0).all(axis=1)
    eye_nose = np.linalg.norm(kp.xy[ok][:, 1:3] - kp.xy[ok][:, None, 0], axis=-1)
    height = kp.box[ok, 3] - kp.box[ok, 1]
    assert np.median(eye_nose / height[:, None]) < 0.1
    # BODY_25B's feet (FOOT6: big toe, small toe, heel; left, right): each within a fifth of the person's height of
    # its own ankle, the heel the nearest, and nearer its own ankle than the other one where the ankles are apart.
    _, feet = read_openpose_dir_with_feet(directory, "cam01")
    height = kp.box[:, 3] - kp.box[:, 1]
    for foot, own, other in ((slice(0, 3), 15, 16), (slice(3, 6), 16, 15)):
        seen = (feet.confidence[:, foot] > 0.3).all(axis=1) & (kp.confidence[:, [15, 16]] > 0.3).all(axis=1)
        to_own = np.linalg.norm(feet.xy[seen, foot] - kp.xy[seen, own, None], axis=-1) / height[seen, None]
        to_other = np.linalg.norm(feet.xy[seen, foot] - kp.xy[seen, other, None], axis=-1) / height[seen, None]
        apart = np.linalg.norm(kp.xy[seen, 15] - kp.xy[seen, 16], axis=-1) / height[seen] > 0.1
        median = np.median(to_own, axis=0)
        assert seen.sum() > 100 and (median < 0.2).all() and median.argmin() == 2, median
        assert (to_own < to_other)[apart].mean() > 0.7
