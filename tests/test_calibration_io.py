"""Calibration files: round trips, units, validation messages, real-layout fixtures and the Pose2Sim demo's QCA."""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np
import pytest

from ringcap.cameras import Camera, Rig
from ringcap.errors import CalibrationError
from ringcap.io.calibration import (WRITABLE_FORMATS, describe_rig, detect_format, read_calibration,
                                    write_calibration)
from test_cameras import look_at, ring_rig

REALDATA = Path(__file__).parents[1] / ".." / "shared" / "realdata"
DEMO_QCA = REALDATA / "pose2sim-demo-multiperson" / "calibration" / "Calib.qca.txt"
SUFFIX = {"toml": ".toml", "opencv_yaml": ".yaml", "opencv_json": ".json", "shelf_json": ".json"}


def mixed_rig() -> Rig:
    """A rig with 4-, 5- and no-coefficient distortion and a portrait camera."""
    base = ring_rig()
    c0, c1, c2, c3 = base.cameras
    return Rig((c0, Camera("side-1", c1.K, [-0.1, 0.02, 0.001, 0.0005], c1.R, c1.t, (1080, 1920)),
                Camera("cam 2", c2.K, [], c2.R, c2.t, c2.image_size), c3))


@pytest.mark.parametrize("fmt", WRITABLE_FORMATS)
def test_round_trip_every_writable_format(fmt: str, tmp_path: Path) -> None:
    rig = mixed_rig()
    path = tmp_path / f"calib{SUFFIX[fmt]}"
    write_calibration(rig, path, fmt)
    again = read_calibration(path, fmt)
    assert again.names == rig.names
    assert again.allclose(rig, atol=1e-9)
    assert not list(tmp_path.glob(".calib*"))  # the atomic writer left no temporary behind


@pytest.mark.parametrize("fmt, name", [("toml", "rig.toml"), ("opencv_yaml", "rig.yml"),
                                       ("opencv_json", "rig.json"), ("shelf_json", "calibration_shelf.json"),
                                       ("shelf_json", "anything.json")])
def test_format_is_detected_from_suffix_and_content(fmt: str, name: str, tmp_path: Path) -> None:
    rig = ring_rig()
    path = tmp_path / name
    write_calibration(rig, path, fmt)
    assert detect_format(path) == fmt
    assert read_calibration(path).allclose(rig, atol=1e-9)


def test_unreadable_suffix_without_fmt_is_refused(tmp_path: Path) -> None:
    with pytest.raises(CalibrationError, match="cannot tell"):
        write_calibration(ring_rig(), tmp_path / "rig.bin")


def test_qca_cannot_be_written(tmp_path: Path) -> None:
    with pytest.raises(NotImplementedError, match="Qualisys"):
        write_calibration(ring_rig(), tmp_path / "rig.qca.txt", "qca")


def _opencv_doc(rig: Rig, scale: float, units: str | None) -> dict:
    doc: dict = {"cameras": [dict(c.to_dict(), t=(c.t * scale).tolist()) for c in rig]}
    if units:
        doc["units"] = units
    return doc


def test_millimetre_files_are_detected_and_converted(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    rig = ring_rig()
    path = tmp_path / "mm.json"
    path.write_text(json.dumps(_opencv_doc(rig, 1000.0, None)))
    with caplog.at_level(logging.INFO, logger="ringcap.io.calibration"):
        got = read_calibration(path)
    assert got.allclose(rig, atol=1e-9)
    assert "millimetres" in caplog.text and "mm.json" in caplog.text
    caplog.clear()
    path.write_text(json.dumps(_opencv_doc(rig, 1.0, None)))
    with caplog.at_level(logging.INFO, logger="ringcap.io.calibration"):
        assert read_calibration(path).allclose(rig, atol=1e-9)
    assert "metres" in caplog.text


def test_declared_units_override_the_magnitude_guess(tmp_path: Path) -> None:
    rig = ring_rig()
    path = tmp_path / "declared.yaml"
    # centres of 5-6 "units" declared as cm are 5-6 cm, although the magnitude alone would say metres
    path.write_text(json.dumps(_opencv_doc(rig, 100.0, "cm")))
    assert read_calibration(path, "opencv_yaml").allclose(rig, atol=1e-9)
    path.write_text(json.dumps(_opencv_doc(rig, 1.0, "mm")))
    small = read_calibration(path, "opencv_yaml")
    assert np.allclose(small.cameras[0].center, rig.cameras[0].center / 1000.0)
    path.write_text(json.dumps(_opencv_doc(rig, 1.0, "furlong")))
    with pytest.raises(CalibrationError, match="furlong"):
        read_calibration(path, "opencv_yaml")


def test_validation_errors_name_file_and_camera(tmp_path: Path) -> None:
    doc = _opencv_doc(ring_rig(), 1.0, "m")
    doc["cameras"][2]["R"] = (np.array(doc["cameras"][2]["R"]) * 1.5).tolist()
    path = tmp_path / "bad_rotation.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(CalibrationError, match=r"bad_rotation\.json.*'cam2'.*not orthonormal"):
        read_calibration(path)
    doc = _opencv_doc(ring_rig(), 1.0, "m")
    del doc["cameras"][1]["K"]
    path.write_text(json.dumps(doc))
    with pytest.raises(CalibrationError, match=r"bad_rotation\.json.*'cam1'.*K"):
        read_calibration(path)
    doc = _opencv_doc(ring_rig(), 1.0, "m")
    doc["cameras"][3]["image_size"] = [1920, 0]
    path.write_text(json.dumps(doc))
    with pytest.raises(CalibrationError, match=r"'cam3'.*image size"):
        read_calibration(path)
    with pytest.raises(CalibrationError, match="not found"):
        read_calibration(tmp_path / "missing.toml")


def test_opencv_layout_accepts_rvec_tvec_and_a_mapping(tmp_path: Path) -> None:
    rig = ring_rig()
    cams = {c.name: {"camera_matrix": c.K.tolist(), "dist_coeffs": c.dist.tolist(), "rvec": c.rvec.tolist(),
                     "tvec": c.t.tolist(), "image_size": list(c.image_size)} for c in rig}
    path = tmp_path / "alt.yaml"
    path.write_text(json.dumps({"units": "m", "cameras": cams}))  # JSON is valid YAML
    assert read_calibration(path).allclose(rig, atol=1e-9)


POSE2SIM_TOML = """
[cam_01]
name = "cam_01"
size = [ 1088.0, 1920.0,]
matrix = [ [ 1681.244873046875, 0.0, 532.97369384375,], [ 0.0, 1681.075439453125, 948.137390140625,], \
[ 0.0, 0.0, 1.0,],]
distortions = [ -0.000721609375, 0.002187234375, 9.5e-06, 1.078125e-05,]
rotation = [ 1.68827548, 1.04832205, -0.41955852,]
translation = [ 0.32110489, 0.95633206, 2.89071305,]
fisheye = false

[cam_02]
name = "cam_02"
size = [ 1088.0, 1920.0,]
matrix = [ [ 1673.729614265625, 0.0, 534.494567875,], [ 0.0, 1673.79724121875, 963.225891109375,], \
[ 0.0, 0.0, 1.0,],]
distortions = [ -0.000747609375, 0.00213728125, 1.51875e-05, 4.546875e-06,]
rotation = [ 1.34975875, 1.59638091, -1.19832858,]
translation = [ -0.11152829, 0.77661848, 3.06755196,]
fisheye = false

[metadata]
adjusted = false
error = 0.0
"""


def test_pose2sim_toml_with_metadata_reads(tmp_path: Path) -> None:
    path = tmp_path / "Calib_qualisys.toml"
    path.write_text(POSE2SIM_TOML)
    rig = read_calibration(path)
    assert rig.names == ("cam_01", "cam_02")
    cam = rig["cam_01"]
    assert cam.image_size == (1088, 1920)
    assert cam.K[0, 0] == 1681.244873046875 and cam.K[1, 2] == 948.137390140625
    assert cam.dist.tolist() == [-0.000721609375, 0.002187234375, 9.5e-06, 1.078125e-05]
    assert np.allclose(cam.R @ cam.R.T, np.eye(3))
    # this is the demo's cam01 as Pose2Sim converts it: its centre is the QCA position in metres
    assert np.allclose(cam.center, [1.4602323709212087, -1.9091590482454608, 1.8965058524092062], atol=1e-6)
    assert np.allclose(rig["cam_02"].center, [2.5820136248568124, 0.7065662881637625, 1.6909818366061595], atol=1e-6)


def test_anipose_toml_in_millimetres_and_fisheye(tmp_path: Path) -> None:
    cam = ring_rig().cameras[0]
    section = (f'[cam_0]\nname = "A"\nsize = [1920, 1080]\nmatrix = {cam.K.tolist()}\n'
               f"distortions = {cam.dist.tolist()}\nrotation = {cam.rvec.tolist()}\n"
               f"translation = {(cam.t * 1000).tolist()}\n")
    path = tmp_path / "anipose.toml"
    path.write_text(section + "fisheye = false\n")
    got = read_calibration(path)["A"]
    assert np.allclose(got.t, cam.t, atol=1e-12) and np.allclose(got.center, cam.center)
    path.write_text(section + "fisheye = true\n")
    with pytest.raises(CalibrationError, match=r"anipose\.toml.*'A'.*fisheye"):
        read_calibration(path)


def _voxelpose_entry(cam: Camera, with_size: bool) -> dict:
    entry = {"k": [[cam.dist[0]], [cam.dist[1]], [cam.dist[4]]], "p": [[cam.dist[2]], [cam.dist[3]]],
             "R": cam.R.tolist(), "T": (cam.center * 1000.0).reshape(3, 1).tolist(),
             "fx": cam.K[0, 0], "fy": cam.K[1, 1], "cx": cam.K[0, 2], "cy": cam.K[1, 2]}
    if with_size:
        entry["image_size"] = list(cam.image_size)
    return entry


def test_voxelpose_shelf_layout_reads_centres_in_mm(tmp_path: Path) -> None:
    rig = Rig(tuple(look_at(c.center, np.array([0.0, 0.0, 1.0]), str(i), c.dist, (1032, 776))
                    for i, c in enumerate(ring_rig())))
    doc = {c.name: _voxelpose_entry(c, with_size=False) for c in rig}
    path = tmp_path / "calibration_shelf.json"
    path.write_text(json.dumps(doc))
    got = read_calibration(path)
    assert got.names == ("0", "1", "2", "3")
    assert got.allclose(rig, atol=1e-9)
    # the same file under another name has no benchmark to take an image size from
    other = tmp_path / "cams.json"
    other.write_text(json.dumps(doc))
    with pytest.raises(CalibrationError, match=r"cams\.json.*'0'.*image_size"):
        read_calibration(other, "shelf_json")
    assert read_calibration(other, "shelf_json", image_size=(1032, 776)).allclose(rig, atol=1e-9)


def test_shelf_layout_with_k_matrix_and_opencv_translation(tmp_path: Path) -> None:
    rig = ring_rig()
    doc = {str(i): {"K": c.K.tolist(), "distCoeff": c.dist.tolist(), "R": c.R.tolist(), "t": (c.t * 1000).tolist(),
                    "image_size": list(c.image_size)} for i, c in enumerate(rig)}
    path = tmp_path / "calibration_campus.json"
    path.write_text(json.dumps(doc))
    got = read_calibration(path)
    assert detect_format(path) == "shelf_json"
    for a, b in zip(got, rig):
        assert np.allclose(a.center, b.center) and np.allclose(a.K, b.K) and np.allclose(a.dist, b.dist)


def test_shelf_json_refuses_what_it_cannot_hold(tmp_path: Path) -> None:
    cam = ring_rig().cameras[0]
    rational = Camera("r", cam.K, [-0.3, 0.1, 0.0, 0.0, 0.0, 0.05, 0.0, 0.0], cam.R, cam.t, cam.image_size)
    with pytest.raises(CalibrationError, match="'r'.*k1..k3"):
        write_calibration(Rig((rational,)), tmp_path / "x.json", "shelf_json")


def test_describe_rig_has_one_line_per_camera() -> None:
    rig = ring_rig()
    lines = describe_rig(rig).splitlines()
    assert len(lines) == 4
    assert lines[0].startswith("cam0") and "1920x1080" in lines[0] and "fx=1400.0" in lines[0]
    assert "(+5.000, +0.300, +2.500) m" in lines[0]


# --- Qualisys ---------------------------------------------------------------------------------------------------
def minimal_qca(viewrotation: int = 0, model: str = "Miqus Video") -> str:
    """One landscape video camera and one marker camera, written by hand in QTM's layout."""
    return f"""<?xml version='1.0' encoding='ASCII'?>
<calibration type="regular">
  <cameras>
    <camera active="1" model="Oqus 700+" serial="marker9" viewrotation="0">
      <fov_video bottom="1023" left="0" right="1279" top="0"/>
      <transform r11="1" r12="0" r13="0" r21="0" r22="1" r23="0" r31="0" r32="0" r33="1" x="0" y="0" z="3000"/>
      <intrinsic centerPointU="40960" centerPointV="32768" focalLengthU="64000" focalLengthV="64000"
        radialDistortion1="0" radialDistortion2="0" radialDistortion3="0" skew="0"
        tangentalDistortion1="0" tangentalDistortion2="0"/>
    </camera>
    <camera active="1" model="{model}" serial="v2" viewrotation="{viewrotation}">
      <fov_video bottom="1087" left="0" right="1919" top="0"/>
      <transform r11="0" r12="1" r13="0" r21="-0.6" r22="0" r23="0.8" r31="0.8" r32="0" r33="0.6"
        x="4000" y="500" z="2000"/>
      <intrinsic centerPointU="61504" centerPointV="34880" focalLengthU="96000" focalLengthV="95680"
        radialDistortion1="-3.2" radialDistortion2="0.64" radialDistortion3="0" skew="0"
        tangentalDistortion1="0.064" tangentalDistortion2="-0.032"/>
    </camera>
  </cameras>
</calibration>
"""


def test_minimal_qca_follows_pose2sims_conversion(tmp_path: Path) -> None:
    path = tmp_path / "lab.qca.txt"
    path.write_text(minimal_qca())
    rig = read_calibration(path)
    assert rig.names == ("v2",)  # the marker camera has no video
    cam = rig["v2"]
    assert cam.image_size == (1920, 1088)
    assert np.allclose(cam.K, [[1500.0, 0.0, 961.0], [0.0, 1495.0, 545.0], [0.0, 0.0, 1.0]])
    assert np.allclose(cam.dist, [-0.05, 0.01, 0.001, -0.0005, 0.0])
    assert np.allclose(cam.center, [4.0, 0.5, 2.0])
    # QTM's camera looks down its own -Z (minus the transform's third row): here (-0.8, 0, -0.6) in the world
    assert np.allclose(cam.R[2], [-0.8, 0.0, -0.6])
    assert np.linalg.det(cam.R) == pytest.approx(1.0)


@pytest.mark.parametrize("quarter_turns", [1, 2, 3])
def test_qca_viewrotation_turns_the_image(quarter_turns: int, tmp_path: Path) -> None:
    upright_path, turned_path = tmp_path / "a.qca.txt", tmp_path / "b.qca.txt"
    upright_path.write_text(minimal_qca(0))
    turned_path.write_text(minimal_qca(90 * quarter_turns))
    upright, turned = read_calibration(upright_path)["v2"], read_calibration(turned_path)["v2"]
    assert np.allclose(turned.center, upright.center)
    pts = np.random.default_rng(3).uniform([-1, -1, 0], [1, 1, 2], size=(50, 3))
    uv = upright.project(pts)
    w, h = upright.image_size
    for _ in range(quarter_turns):  # clockwise: (u, v) -> (h - 1 - v, u), and the image becomes h x w
        uv = np.stack([h - 1 - uv[:, 1], uv[:, 0]], axis=1)
        w, h = h, w
    assert turned.image_size == (w, h)
    assert np.allclose(turned.project(pts), uv, atol=1e-9)


def test_qca_rejects_an_odd_viewrotation(tmp_path: Path) -> None:
    path = tmp_path / "odd.qca.txt"
    path.write_text(minimal_qca(45))
    with pytest.raises(CalibrationError, match=r"odd\.qca\.txt.*'v2'.*viewrotation 45"):
        read_calibration(path)


needs_realdata = pytest.mark.skipif(not DEMO_QCA.is_file(), reason=f"real data absent: {DEMO_QCA} (../shared/realdata)")


@pytest.fixture(scope="module")
def demo_rig() -> Rig:
    return read_calibration(DEMO_QCA)


@pytest.mark.realdata
@needs_realdata
def test_demo_qca_reads_four_portrait_cameras(demo_rig: Rig) -> None:
    assert detect_format(DEMO_QCA) == "qca"
    assert demo_rig.names == ("cam01", "cam02", "cam03", "cam04")
    for cam in demo_rig:
        assert cam.image_size == (1088, 1920)
        assert np.allclose(cam.R @ cam.R.T, np.eye(3), atol=1e-9) and np.linalg.det(cam.R) == pytest.approx(1.0)
        assert 1600 < cam.K[0, 0] < 1750 and abs(cam.K[0, 0] - cam.K[1, 1]) < 2  # ~9.3 mm lens on a portrait sensor
        assert 0 < cam.K[0, 2] < 1088 and 0 < cam.K[1, 2] < 1920
    assert demo_rig["cam01"].K[0, 0] == pytest.approx(107599.671875 / 64)
    assert np.allclose(demo_rig["cam03"].center, [-3.21686586729648, 2.2311786368869416, 2.08819103027083])


@pytest.mark.realdata
@needs_realdata
def test_demo_qca_cameras_look_at_the_capture_volume(demo_rig: Rig) -> None:
    centres = np.stack([c.center for c in demo_rig])
    assert (np.linalg.norm(centres, axis=1) < 20).all() and (centres[:, 2] > 1.0).all()  # metres, above the floor
    volume = centres.mean(axis=0)
    floor_point = np.array([volume[0], volume[1], 0.0])
    for cam in demo_rig:
        axis = cam.R[2]  # optical axis in the world
        to_volume = (volume - cam.center) / np.linalg.norm(volume - cam.center)
        assert axis @ to_volume > np.cos(np.radians(30)), cam.name
        for point in (np.zeros(3), floor_point, floor_point + [0, 0, 1.0]):
            u, v = cam.project(point)
            assert 0 <= u < cam.image_size[0] and 0 <= v < cam.image_size[1], (cam.name, point, u, v)
        # world Z is up: a point 1 m above the floor point appears higher in the image (smaller v)
        assert cam.project(floor_point + [0, 0, 1.0])[1] < cam.project(floor_point)[1] - 100, cam.name


@pytest.mark.realdata
@needs_realdata
def test_demo_qca_views_agree_with_each_other(demo_rig: Rig) -> None:
    # a point seen by all four cameras: its pixels' rays meet there, and every pair is epipolar-consistent
    point = np.array([0.2, -0.1, 1.2])
    pixels = demo_rig.project(point)
    origins, dirs = zip(*(cam.rays(uv) for cam, uv in zip(demo_rig, pixels)))
    A = sum(np.eye(3) - np.outer(d, d) for d in dirs)  # least-squares intersection of the rays
    rhs = sum((np.eye(3) - np.outer(d, d)) @ o for o, d in zip(origins, dirs))
    assert np.allclose(np.linalg.solve(A, rhs), point, atol=1e-6)
    names = demo_rig.names
    for i, a in enumerate(names):
        for j, b in enumerate(names):
            if i != j:
                assert demo_rig.epipolar_distance(a, b, pixels[i], pixels[j]) < 1e-6
                assert demo_rig.epipolar_distance(a, b, pixels[i], pixels[j] + [0.0, 25.0]) > 1.0


# Two cameras of data/shelf/calibration.json as the 4D Association repository ships it (flat K, flat RT, imgSize).
FOUR_D_ASSOCIATION_SHELF = """{
 "0": {"K": [1.0635121e+03, 0.0, 5.1173825e+02, 0.0, 1.0718636e+03, 3.5008829e+02, 0.0, 0.0, 1.0],
       "RT": [0.65097713, -0.7587173, 0.02402735, -0.5942785, -0.01886197, -0.04781039, -0.99867845, 0.9719739,
              0.758863, 0.649664, -0.045434, 2.624511],
       "imgSize": [1032, 776]},
 "1": {"K": [1.0976978e+03, 0.0, 5.2165216e+02, 0.0, 1.0866685e+03, 3.7658707e+02, 0.0, 0.0, 1.0],
       "RT": [-0.01677109, -0.9998355, 0.00692612, 0.24584039, -0.02943505, -0.00643066, -0.99954623, 0.862727,
              0.999426, -0.016967, -0.029322, 3.543943],
       "imgSize": [1032, 776]}
}"""


def test_4d_association_shelf_calibration_reads(tmp_path: Path) -> None:
    path = tmp_path / "calibration.json"  # the repository's name: no benchmark in it, the layout decides
    path.write_text(FOUR_D_ASSOCIATION_SHELF)
    assert detect_format(path) == "shelf_json"
    rig = read_calibration(path)
    assert rig.names == ("0", "1")
    doc = json.loads(FOUR_D_ASSOCIATION_SHELF)
    for cam in rig:
        Rt = np.array(doc[cam.name]["RT"]).reshape(3, 4)
        assert cam.image_size == (1032, 776)
        assert np.array_equal(cam.K, np.array(doc[cam.name]["K"]).reshape(3, 3))
        assert np.array_equal(cam.R, Rt[:, :3]) and np.array_equal(cam.t, Rt[:, 3])  # metres: t is a few m
        assert cam.dist.size == 0 or not np.any(cam.dist)
    # read as metres, the cameras stand 0.5-2 m up, 2-4 m from the shelf, and all see the world origin in their image
    assert all(0.5 < c.center[2] < 2.0 and 2.0 < np.linalg.norm(c.center[:2]) < 4.0 for c in rig)
    uv = rig.project(np.zeros((1, 3)))[:, 0]  # (C, 2) px
    assert np.all((uv > 0) & (uv < [1032, 776]))


def test_4d_association_serialized_layout_reads(tmp_path: Path) -> None:
    """What 4D Association's SerializeCameras writes: flat K and R (or a Rodrigues R), T the translation."""
    rig = ring_rig()
    doc = {}
    for i, c in enumerate(rig):
        R = c.R.reshape(-1).tolist() if i % 2 == 0 else c.rvec.tolist()
        doc[c.name] = {"K": c.K.reshape(-1).tolist(), "R": R, "T": c.t.tolist(), "imgSize": list(c.image_size),
                       "distCoeff": c.dist.tolist(), "rectifyAlpha": 0.0}
    path = tmp_path / "serialized.json"
    path.write_text(json.dumps(doc))
    assert read_calibration(path).allclose(rig, atol=1e-9)


def test_unknown_layout_error_lists_the_layouts_read(tmp_path: Path) -> None:
    path = tmp_path / "calib.json"
    path.write_text(json.dumps({"0": {"intrinsics": [1, 2, 3], "pose": [0] * 16}}))
    with pytest.raises(CalibrationError, match=r"calib\.json: camera '0': KeyError: missing or malformed") as err:
        read_calibration(path)
    for needle in ("VoxelPose", "4D Association", "RT (12", "toml", "opencv_json", "qca"):
        assert needle in str(err.value)
    path.write_text(json.dumps({"cameras": {"a": {"K": np.eye(3).tolist()}}}))
    with pytest.raises(CalibrationError, match=r"'a'.*plain JSON: cameras"):
        read_calibration(path)


@pytest.mark.parametrize("size_keys", [{"size": [1920, 1080]}, {"imageSize": [1920, 1080]},
                                       {"imgSize": [1920, 1080]}, {"image_width": 1920, "image_height": 1080},
                                       {"width": 1920.0, "height": 1080.0}])
def test_opencv_json_reads_common_image_size_spellings(size_keys: dict, tmp_path: Path) -> None:
    rig = ring_rig()  # every camera 1920 x 1080
    doc = _opencv_doc(rig, 1.0, "m")
    for cam in doc["cameras"]:
        del cam["image_size"]
        cam.update(size_keys)
    path = tmp_path / "rig.json"
    path.write_text(json.dumps(doc))
    assert [c.image_size for c in read_calibration(path)] == [(1920, 1080)] * len(rig)


def test_missing_or_zero_image_size_is_refused_unless_given(tmp_path: Path) -> None:
    rig = ring_rig()
    doc = _opencv_doc(rig, 1.0, "m")
    del doc["cameras"][1]["image_size"]
    path = tmp_path / "nosize.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(CalibrationError, match=r"nosize\.json: camera 'cam1': no image size \(looked for image_size"):
        read_calibration(path)
    # a size per camera (what ingest passes from the bout's videos) fills in only where the file has none
    got = read_calibration(path, image_size={"cam1": (1280, 720), "cam2": (640, 480)})
    assert got["cam1"].image_size == (1280, 720) and got["cam2"].image_size == rig["cam2"].image_size
    with pytest.raises(CalibrationError, match="'cam1': no image size"):
        read_calibration(path, image_size={"cam0": (1280, 720)})
    doc["cameras"][1]["size"] = [0, 0]
    path.write_text(json.dumps(doc))
    with pytest.raises(CalibrationError, match=r"nosize\.json: camera 'cam1': image size from key 'size' must be "
                                               r"positive"):
        read_calibration(path, image_size=(1920, 1080))
    toml_path = tmp_path / "nosize.toml"
    write_calibration(rig, toml_path)
    toml_path.write_text(toml_path.read_text().replace("size = [\n    1920,\n    1080,\n]\n", "", 1))
    with pytest.raises(CalibrationError, match=r"nosize\.toml: camera 'cam0': no image size"):
        read_calibration(toml_path)


def test_a_bout_with_videos_gives_the_size_a_calibration_lacks(tmp_path: Path) -> None:
    """What the ingest adapter does: the videos' declared sizes fill in for a calibration without any."""
    from ringcap.io.video import video_size
    from support import tiny_rig, write_video

    rig = tiny_rig()
    videos = {}
    for cam in rig:
        videos[cam.name] = tmp_path / f"{cam.name}.mp4"
        write_video(videos[cam.name], cam, 2)
    doc = _opencv_doc(rig, 1.0, "m")
    for entry in doc["cameras"]:
        del entry["image_size"]
    path = tmp_path / "nosize.json"
    path.write_text(json.dumps(doc))
    sizes = {name: video_size(video, name) for name, video in videos.items()}
    assert read_calibration(path, image_size=sizes).allclose(rig, atol=1e-9)
