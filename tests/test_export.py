"""ringcap.export: table schemas and validator, AMASS / TRC / USD round trips, the table-first hive-partitioned dataset
(read as it is by pyarrow.dataset, DuckDB and Polars), and the export + dataset rules end to end on a tiny synthetic
bout."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute  # noqa: F401  (pa.compute)
import pyarrow.dataset as ds
import pyarrow.parquet as pq
import pytest

from ringcap.associate import AssociationSettings, associate, write_association
from ringcap.body import forward_numpy, load_body_model
from ringcap.cameras import Camera, Rig
from ringcap.errors import StageError
from ringcap.export import (TABLES, ExportSettings, SmplMotion, dataset_card_markdown, export_bout,
                            joint_tracks_from_joints3d, open_dataset_table, partition_path, partition_summary,
                            partition_table, smpl_motions_from_table, validate_table, write_partition_table)
from ringcap.export.trc import UP_AXIS_ROTATION
from ringcap.export.usd import build_bout_stage, validation_errors, write_bout_usd
from ringcap.io import ground_truth as gt
from ringcap.io.calibration import read_calibration
from ringcap.io.keypoints2d import read_camera_set, write_keypoints2d
from ringcap.io.parquet import write_table
from ringcap.joints import COCO17, SMPL24
from ringcap.source2d import noisy_keypoints_from_ground_truth, stable_seed
from ringcap.triangulate.noise import NoiseSettings
from ringcap.triangulate.stage import TriangulationSettings, triangulate_bout

REPO = Path(__file__).resolve().parents[1]
FPS = 30.0


@pytest.fixture(scope="module")
def body():
    return load_body_model()


@pytest.fixture(scope="module")
def bout(tiny_synthetic_bout):
    return tiny_synthetic_bout


@pytest.fixture(scope="module")
def motions(bout):
    return smpl_motions_from_table(pq.read_table(bout / "ground_truth" / "smpl.parquet"))


@pytest.fixture(scope="module")
def gt_joints(bout):
    """person -> (frames (T,), smpl24 (T, 24, 3) m) from the ground-truth Parquet."""
    table = gt.read_ground_truth(bout / "ground_truth" / "joints3d.parquet", gt.KIND_JOINTS3D)
    person = table["person"].to_numpy()
    frame = table["frame"].to_numpy()
    smpl24 = gt.fixed_list_to_numpy(table["smpl24_m"], (24, 3))
    return {int(p): (frame[person == p], smpl24[person == p]) for p in np.unique(person)}


@pytest.fixture(scope="module")
def stage_files(bout, tmp_path_factory):
    """The stage tables of the bout's first two cameras, written by the real writers with the adapters' metadata."""
    out = tmp_path_factory.mktemp("stages")
    rig = read_calibration(bout / "calibration.toml").subset(["cam01", "cam02"])
    truth = gt.read_ground_truth(bout / "ground_truth" / "keypoints2d.parquet", gt.KIND_KEYPOINTS2D)
    kp_paths = []
    for cam in rig.names:
        kp = noisy_keypoints_from_ground_truth(truth, cam, NoiseSettings(), stable_seed("tiny", cam))
        kp_paths.append(out / f"kp_{cam}.parquet")
        write_keypoints2d(kp, kp_paths[-1], {"bout": "tiny", "camera": cam, "source": "ground_truth+noise"})
    keypoints = read_camera_set(kp_paths)
    association = associate(keypoints, rig, AssociationSettings(n_persons=2))
    write_association(association, out / "association.parquet", {"bout": "tiny", "camset": "pair"})
    joints = triangulate_bout(keypoints, association, rig, TriangulationSettings(), fps_hz=FPS, bout="tiny")
    write_table(joints.to_table(), out / "joints3d.parquet", kind="joints3d",
                extra={**joints.table_metadata(), "bout": "tiny", "camset": "pair", "fps": FPS})
    return {"keypoints2d": kp_paths, "association": [out / "association.parquet"],
            "joints3d": [out / "joints3d.parquet"], "gt_smpl": [bout / "ground_truth" / "smpl.parquet"],
            "gt_joints3d": [bout / "ground_truth" / "joints3d.parquet"], "rig": rig}


FILL = {"bout": "tiny", "camset": "pair", "cameras": ["cam01", "cam02"], "fps": FPS}
HASHES = {"keypoints2d": "k" * 16, "association": "a" * 16, "joints3d": "j" * 16}


def _sources(stage_files):
    return {k: v for k, v in stage_files.items() if k != "rig"}


def _write_pair(root, sources, fill, hashes=None) -> dict[str, Path]:
    """Every table of ``sources`` (kind -> stage files) as the dataset_table rule writes them; kind -> path."""
    written = {}
    for kind, paths in sources.items():
        table, meta = partition_table(kind, paths, fill, (hashes or {}).get(kind))
        written[kind] = write_partition_table(partition_path(root, kind, fill["bout"], fill["camset"]), kind, table,
                                              meta)
    return written


# --- schemas ------------------------------------------------------------------------------------------------------

def test_every_existing_table_kind_validates_after_partition_fill(stage_files, tmp_path):
    written = _write_pair(tmp_path / "dataset", _sources(stage_files), FILL, HASHES)
    assert set(written) == {"keypoints2d", "association", "joints3d", "gt_smpl", "gt_joints3d"}
    for path in written.values():
        validate_table(path)  # raises on any problem
    validate_table(stage_files["gt_smpl"][0])  # ground truth is valid as the synth writes it
    validate_table(stage_files["gt_joints3d"][0])
    validate_table(Path(stage_files["gt_smpl"][0]).with_name("keypoints2d.parquet"))
    meta = json.loads(pq.read_schema(written["joints3d"]).metadata[b"ringcap"])
    assert meta["config_hash"] == "j" * 16 and meta["camset"] == "pair" and meta["joint_names"] == list(COCO17)
    kp = json.loads(pq.read_schema(written["keypoints2d"]).metadata[b"ringcap"])
    assert "camera" not in kp and kp["cameras"] == ["cam01", "cam02"]


def test_stage_files_without_config_hash_are_reported(stage_files):
    with pytest.raises(StageError, match=r"joints3d\.parquet.*not a valid 'joints3d' table.*lacks.*config_hash"):
        validate_table(stage_files["joints3d"][0])


def test_validator_names_each_problem(stage_files, tmp_path):
    table = pq.read_table(stage_files["joints3d"][0])
    meta = {**json.loads(table.schema.metadata[b"ringcap"]), "config_hash": "x" * 16}
    broken = table.drop_columns(["source"]).set_column(
        table.schema.get_field_index("frame"), "frame", table["frame"].cast(pa.int64()))
    write_table(broken, tmp_path / "broken.parquet", kind="joints3d",
                extra={**{k: v for k, v in meta.items() if k != "fps"}, "joint_names": list(SMPL24), "extra": 1})
    with pytest.raises(StageError) as err:
        validate_table(tmp_path / "broken.parquet")
    message = str(err.value)
    for needle in ("column 'source' is missing", "column 'frame' has type int64, expected int32",
                   "metadata lacks ['fps']", "metadata 'joint_names'"):
        assert needle in message, message
    write_table(table.append_column("mystery", pa.array(np.zeros(len(table)))), tmp_path / "extra.parquet",
                kind="joints3d", extra=meta)
    with pytest.raises(StageError, match="undocumented column"):
        validate_table(tmp_path / "extra.parquet")
    write_table(table, tmp_path / "odd.parquet", kind="nonsense",
                extra={k: v for k, v in meta.items() if k != "kind"})
    with pytest.raises(StageError, match="unknown table kind 'nonsense'"):
        validate_table(tmp_path / "odd.parquet")
    pq.write_table(table.replace_schema_metadata({}), tmp_path / "plain.parquet")
    with pytest.raises(StageError, match="no ringcap metadata"):
        validate_table(tmp_path / "plain.parquet")
    (tmp_path / "text.parquet").write_text("not parquet")
    with pytest.raises(StageError, match="not a readable Parquet file"):
        validate_table(tmp_path / "text.parquet")


def test_formats_doc_holds_the_registry():
    from ringcap.io.tables import render_formats_doc

    doc = (REPO / "docs" / "formats.md").read_text(encoding="utf-8")
    assert doc == render_formats_doc(doc), "regenerate with: .venv/bin/python -m ringcap.io.tables docs/formats.md"
    for spec in TABLES.values():
        assert f"### `{spec.kind}`" in doc
    assert "## Conventions" in doc and "## Interop files" in doc  # the prose around the tables is kept


# --- AMASS and TRC ------------------------------------------------------------------------------------------------

def test_amass_npz_round_trip_reproduces_ground_truth_joints(motions, gt_joints, body, tmp_path):
    summary = export_bout(tmp_path / "exp", bout="tiny", camset="all", fps_hz=FPS, joints=[], motions=motions,
                          smpl_source="ground_truth", body=body, rig=None, settings=ExportSettings())
    assert sorted(summary["files"]["amass"]) == ["person0_poses.npz", "person1_poses.npz"]
    for motion in motions:
        with np.load(tmp_path / "exp" / f"person{motion.person_id}_poses.npz", allow_pickle=False) as npz:
            assert npz["poses"].shape == (motion.n_frames, 72) and npz["trans"].shape == (motion.n_frames, 3)
            assert float(npz["mocap_framerate"]) == FPS and str(npz["gender"]) == body.gender
            assert str(npz["up_axis"]) == "Z" and str(npz["source"]) == "ground_truth"
            poses, trans, betas = npz["poses"], npz["trans"], npz["betas"]
            np.testing.assert_array_equal(npz["frames"], gt_joints[motion.person_id][0])
        _, joints, _ = forward_numpy(body, betas, poses[:, :3], poses[:, 3:].reshape(-1, 23, 3), trans)
        np.testing.assert_allclose(joints, gt_joints[motion.person_id][1], atol=1e-5)


def parse_trc(path: Path) -> dict:
    """A small TRC reader: header fields, marker names, frames, times and (T, M, 3) values (NaN for blanks)."""
    lines = path.read_text(encoding="utf-8").split("\n")
    assert lines[0].split("\t")[:3] == ["PathFileType", "4", "(X/Y/Z)"] and lines[0].split("\t")[3] == path.name
    header = dict(zip(lines[1].split("\t"), lines[2].split("\t")))
    names = [n for n in lines[3].split("\t")[2:] if n]
    axes = lines[4].split("\t")[2:]
    assert axes == [f"{a}{i}" for i in range(1, len(names) + 1) for a in "XYZ"]
    assert lines[5] == ""
    rows = [ln.split("\t") for ln in lines[6:] if ln]
    values = np.array([[float(c) if c else np.nan for c in r[2:]] for r in rows]).reshape(len(rows), len(names), 3)
    return {"header": header, "names": names, "frames": np.array([int(r[0]) for r in rows]),
            "times": np.array([float(r[1]) for r in rows]), "values": values}


def test_trc_files_read_back(stage_files, motions, gt_joints, body, tmp_path):
    tracks = joint_tracks_from_joints3d(pq.read_table(stage_files["joints3d"][0]))
    settings = ExportSettings(trc_units="mm", trc_up_axis="Y")
    export_bout(tmp_path / "exp", bout="tiny", camset="pair", fps_hz=FPS, joints=tracks, motions=motions,
                smpl_source="ground_truth", body=body, rig=None, settings=settings)
    track = tracks[0]
    trc = parse_trc(tmp_path / "exp" / f"person{track.person_id}_coco17.trc")
    h = trc["header"]
    assert (h["Units"], float(h["DataRate"]), float(h["CameraRate"]), float(h["OrigDataRate"])) == ("mm", FPS, FPS, FPS)
    assert int(h["NumFrames"]) == len(track.frame) and int(h["NumMarkers"]) == 17 and trc["names"] == list(COCO17)
    assert int(h["OrigDataStartFrame"]) == track.frame[0] + 1
    np.testing.assert_array_equal(trc["frames"], track.frame + 1)
    np.testing.assert_allclose(trc["times"], track.frame / FPS, atol=1e-6)
    world = trc["values"] @ UP_AXIS_ROTATION["Y"] / 1000.0  # back to the Z-up world, metres
    np.testing.assert_allclose(world, track.points, atol=1e-6)
    assert np.isnan(trc["values"]).any() == np.isnan(track.points).any()

    smpl = parse_trc(tmp_path / "exp" / "person1_smpl24.trc")
    assert smpl["names"] == list(SMPL24)
    up = smpl["values"][..., 1]
    assert up.min() > -50.0 and up.max() > 1000.0  # Y is up: feet on the floor, heads well above (mm)
    np.testing.assert_allclose(smpl["values"] @ UP_AXIS_ROTATION["Y"] / 1000.0, gt_joints[1][1], atol=2e-6)

    export_bout(tmp_path / "m", bout="tiny", camset="pair", fps_hz=FPS, joints=tracks, motions=None,
                smpl_source="none", body=body, rig=None, settings=ExportSettings(trc_units="m", trc_up_axis="Z"))
    metres = parse_trc(tmp_path / "m" / f"person{track.person_id}_coco17.trc")
    assert metres["header"]["Units"] == "m"
    np.testing.assert_allclose(metres["values"], track.points, atol=1e-6)
    assert not list((tmp_path / "m").glob("*.usd"))  # no SMPL motion: no USD, no AMASS


# --- USD ----------------------------------------------------------------------------------------------------------

def _off_centre_rig(rig: Rig) -> Rig:
    """The rig with a shifted principal point and non-square pixels, to test the USD camera fully."""
    cams = []
    for cam in rig:
        K = cam.K.copy()
        K[0, 2] += 7.0
        K[1, 2] -= 4.0
        K[1, 1] *= 1.05
        cams.append(Camera(cam.name, K, cam.dist, cam.R, cam.t, cam.image_size))
    return Rig(tuple(cams))


def test_usd_round_trip_joints_mesh_cameras_and_compliance(bout, motions, gt_joints, body, tmp_path):
    from pxr import Gf, Usd, UsdGeom, UsdSkel

    rig = _off_centre_rig(read_calibration(bout / "calibration.toml"))
    path = tmp_path / "tiny.usd"
    write_bout_usd(path, motions, body, rig, fps_hz=FPS, metadata={"bout": "tiny", "source": "ground_truth"})
    assert validation_errors(path) == []

    stage = Usd.Stage.Open(str(path))
    assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0 and UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z
    assert stage.GetTimeCodesPerSecond() == FPS
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (0.0, float(motions[0].frame[-1]))
    assert stage.GetRootLayer().customLayerData["ringcap:source"] == "ground_truth"
    cache = UsdSkel.Cache()
    for motion in motions:
        root = UsdSkel.Root(stage.GetPrimAtPath(f"/Bout/Boxers/person_{motion.person_id}"))
        cache.Populate(root, Usd.PrimDefaultPredicate)
        query = cache.GetSkelQuery(UsdSkel.Skeleton(root.GetPrim().GetChild("Skel")))
        assert [j.split("/")[-1] for j in query.GetJointOrder()] == list(SMPL24)
        skinning = cache.ComputeSkelBindings(root, Usd.PrimDefaultPredicate)[0].GetSkinningTargets()[0]
        rest_points = UsdGeom.Mesh(skinning.GetPrim()).GetPointsAttr().Get()
        vertices, joints, _ = forward_numpy(body, motion.betas, motion.global_orient, motion.body_pose, motion.transl)
        frames, truth = gt_joints[motion.person_id]
        np.testing.assert_array_equal(frames, motion.frame)
        for t, frame in enumerate(motion.frame):
            code = Usd.TimeCode(float(frame))
            world = np.array(query.ComputeJointSkelTransforms(code))[:, 3, :3]
            np.testing.assert_allclose(world, joints[t], atol=1e-5)  # the body model's joints
            np.testing.assert_allclose(world, truth[t], atol=1e-5)  # the Parquet's
            if t % 15 == 0:
                points = type(rest_points)(rest_points)
                assert skinning.ComputeSkinnedPoints(query.ComputeSkinningTransforms(code), points, code)
                np.testing.assert_allclose(np.array(points), vertices[t], atol=1e-5)

    rng = np.random.default_rng(0)
    world_points = rng.uniform([-2, -2, 0], [2, 2, 2], (40, 3))
    for cam in rig:
        usd_cam = UsdGeom.Camera(stage.GetPrimAtPath(f"/Bout/Cameras/{cam.name}")).GetCamera(Usd.TimeCode(0))
        to_ndc = usd_cam.frustum.ComputeViewMatrix() * usd_cam.frustum.ComputeProjectionMatrix()
        w, h = cam.image_size
        ndc = np.array([to_ndc.Transform(Gf.Vec3d(*p)) for p in world_points])
        uv = np.stack([(ndc[:, 0] + 1) / 2 * w - 0.5, (1 - ndc[:, 1]) / 2 * h - 0.5], axis=-1)
        np.testing.assert_allclose(uv, cam.project(world_points, distort=False), atol=1e-3)


def _motions_in_world(motions, body, world: np.ndarray) -> list[SmplMotion]:
    """The motions moved rigidly by ``world`` (4, 4): the root turned, the pelvis moved (SMPL's translation is the
    pelvis' world position less its rest position)."""
    from scipy.spatial.transform import Rotation

    from ringcap.body import rest_joints

    out = []
    for m in motions:
        pelvis = rest_joints(body, m.betas)[0]
        orient = (Rotation.from_matrix(world[:3, :3]) * Rotation.from_rotvec(m.global_orient)).as_rotvec()
        transl = (m.transl + pelvis) @ world[:3, :3].T + world[:3, 3] - pelvis
        out.append(SmplMotion(m.person_id, m.frame, m.betas, orient, m.body_pose, transl))
    return out


@pytest.mark.parametrize("moved", [False, True])
def test_usd_floor_is_where_the_ground_stage_put_it(motions, body, tmp_path, moved):
    """/Bout/Floor places the floor frame: its plane is the floor, the people stand on it (heights over it as over
    the synthetic floor z = 0), also where the calibration's world is tilted 10 deg and its floor at z = -1.3 m."""
    from pxr import Usd, UsdGeom, UsdSkel
    from scipy.spatial.transform import Rotation

    from ringcap.ground import floor_frame

    world = np.eye(4)
    if moved:
        world[:3, :3] = (Rotation.from_euler("z", 40, degrees=True)
                         * Rotation.from_euler("x", 10, degrees=True)).as_matrix()
        world[:3, 3] = [0.7, -2.1, -1.3]
    w2f_original = floor_frame(np.array([0.0, 0.0, 1.0]), 0.0, np.array([0.3, -0.2, 0.9]))
    world_to_floor = w2f_original @ np.linalg.inv(world)  # the same floor, seen from the moved world
    these = _motions_in_world(motions, body, world)
    path = tmp_path / "floor.usd"
    write_bout_usd(path, these, body, None, fps_hz=FPS, world_to_floor=world_to_floor, floor_source="sheet")
    assert validation_errors(path) == []
    stage = Usd.Stage.Open(str(path))
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z and UsdGeom.GetStageMetersPerUnit(stage) == 1.0
    floor = stage.GetPrimAtPath("/Bout/Floor")
    assert floor.GetCustomDataByKey("ringcap:floor_source") == "sheet"
    floor_to_world = np.array(UsdGeom.Xformable(floor).ComputeLocalToWorldTransform(Usd.TimeCode.Default())).T
    np.testing.assert_allclose(floor_to_world, np.linalg.inv(world_to_floor), atol=1e-9)
    np.testing.assert_allclose(np.array(floor.GetAttribute("ringcap:worldToFloor").Get()).T, world_to_floor,
                               atol=1e-9)
    # The plane's corners, in the bout's world, lie on the floor (height 0 in the floor frame and in the original
    # world's z), and the plane covers every pelvis position.
    plane = UsdGeom.Plane(stage.GetPrimAtPath("/Bout/Floor/Plane"))
    assert plane.GetAxisAttr().Get() == UsdGeom.Tokens.z
    to_world = np.array(plane.ComputeLocalToWorldTransform(Usd.TimeCode.Default())).T
    w, ln = plane.GetWidthAttr().Get(), plane.GetLengthAttr().Get()
    corners = np.array([[sx * w / 2, sy * ln / 2, 0.0, 1.0] for sx in (-1, 1) for sy in (-1, 1)]) @ to_world.T
    np.testing.assert_allclose((corners @ world_to_floor.T)[:, 2], 0.0, atol=1e-9)
    np.testing.assert_allclose((corners @ np.linalg.inv(world).T)[:, 2], 0.0, atol=1e-9)
    cache = UsdSkel.Cache()
    for original, motion in zip(motions, these):
        root = UsdSkel.Root(stage.GetPrimAtPath(f"/Bout/Boxers/person_{motion.person_id}"))
        cache.Populate(root, Usd.PrimDefaultPredicate)
        query = cache.GetSkelQuery(UsdSkel.Skeleton(root.GetPrim().GetChild("Skel")))
        _, joints, _ = forward_numpy(body, original.betas, original.global_orient, original.body_pose,
                                     original.transl)  # (T, 24, 3) on the synthetic floor z = 0
        for t in range(0, motion.n_frames, 9):
            skel = np.array(query.ComputeJointSkelTransforms(Usd.TimeCode(float(motion.frame[t]))))[:, 3, :3]
            in_floor = skel @ world_to_floor[:3, :3].T + world_to_floor[:3, 3]
            np.testing.assert_allclose(in_floor[:, 2], joints[t, :, 2], atol=1e-5)  # heights over the floor
            local = np.c_[in_floor, np.ones(24)] @ np.linalg.inv(to_world @ np.linalg.inv(floor_to_world)).T
            assert (np.abs(local[0, :2]) < [w / 2, ln / 2]).all()  # the pelvis is over the plane
    if moved:  # the tilted world's own z is not the height: the floor prim is what says where the floor is
        assert np.abs(np.array([m.transl[:, 2] - o.transl[:, 2] for m, o in zip(these, motions)])).max() > 0.5


def test_usd_without_a_floor_has_no_floor_prim(motions, body):
    stage = build_bout_stage(motions, body, None, fps_hz=FPS)
    assert not stage.GetPrimAtPath("/Bout/Floor").IsValid()
    with pytest.raises(StageError, match="not a rigid"):
        build_bout_stage(motions, body, None, fps_hz=FPS, world_to_floor=2 * np.eye(4))


def test_usd_checker_reports_a_broken_binding(motions, body, tmp_path):
    from pxr import UsdSkel

    stage = build_bout_stage(motions[:1], body, None, fps_hz=FPS)
    stage.GetPrimAtPath("/Bout/Boxers/person_0/Body").RemoveAPI(UsdSkel.BindingAPI)
    stage.GetRootLayer().Export(str(tmp_path / "broken.usda"))
    errors = validation_errors(tmp_path / "broken.usda")
    assert any("SkelBindingAPI" in e for e in errors), errors


def test_usd_hides_a_boxer_on_frames_without_him(motions, body):
    from pxr import Usd, UsdGeom

    m = motions[1]
    keep = np.r_[0:5, 10:m.n_frames]
    gappy = SmplMotion(m.person_id, m.frame[keep], m.betas, m.global_orient[keep], m.body_pose[keep], m.transl[keep])
    stage = build_bout_stage([motions[0], gappy], body, None, fps_hz=FPS)
    boxer = UsdGeom.Imageable(stage.GetPrimAtPath(f"/Bout/Boxers/person_{m.person_id}"))
    seen = [boxer.ComputeVisibility(Usd.TimeCode(float(f))) for f in m.frame]
    assert [s == UsdGeom.Tokens.invisible for s in seen] == [5 <= i < 10 for i in range(m.n_frames)]
    other = UsdGeom.Imageable(stage.GetPrimAtPath(f"/Bout/Boxers/person_{motions[0].person_id}"))
    assert other.ComputeVisibility(Usd.TimeCode(7.0)) == UsdGeom.Tokens.inherited


def test_changing_betas_are_refused(bout):
    table = pq.read_table(bout / "ground_truth" / "smpl.parquet")
    width = table.schema.field("betas").type.list_size
    betas = gt.fixed_list_to_numpy(table["betas"], (width,)).copy()
    betas[3, 0] += 0.5
    table = table.set_column(table.schema.get_field_index("betas"), "betas",
                             pa.FixedSizeListArray.from_arrays(pa.array(betas.reshape(-1), pa.float32()), width))
    with pytest.raises(StageError, match="betas change over time"):
        smpl_motions_from_table(table, where="smpl.parquet")


# --- dataset ------------------------------------------------------------------------------------------------------

def test_hive_dataset_reads_all_partitions_and_rewrites_only_one(stage_files, tmp_path):
    root = tmp_path / "dataset"
    sources = _sources(stage_files)
    for bout_id in ("b1", "02"):
        _write_pair(root, sources, {**FILL, "bout": bout_id}, HASHES)
    assert sorted(p.name for p in root.iterdir()) == sorted(sources)  # table directories only
    joints = open_dataset_table(root, "joints3d").to_table()
    one = pq.read_table(stage_files["joints3d"][0])
    assert joints.num_rows == 2 * one.num_rows
    assert sorted(set(joints["bout"].to_pylist())) == ["02", "b1"]  # partition keys stay strings
    assert set(joints["camset"].to_pylist()) == {"pair"}

    kept = partition_path(root, "joints3d", "02", "pair")
    before = (kept.stat().st_mtime_ns, kept.read_bytes())
    _write_pair(root, {"joints3d": sources["joints3d"]}, {**FILL, "bout": "b1"}, HASHES)
    assert (kept.stat().st_mtime_ns, kept.read_bytes()) == before  # another bout's file is not touched
    assert not [p for p in root.rglob(".*")]  # no temporaries left

    summary = partition_summary(root, "02", "pair")
    assert summary["persons"] == 2 and summary["tables"]["joints3d"] == one.num_rows and summary["fps"] == FPS
    frames = set(pq.read_table(stage_files["keypoints2d"][0], columns=["frame"])["frame"].to_pylist())
    assert summary["frames"] >= len(frames) > 0
    manifest = {"bouts": [{"bout": "02", "camset": "pair", "status": "ok", "reasons": [], "frames": 45},
                          {"bout": "b1", "camset": "pair", "status": "failed", "reasons": ["fit: diverged"]}],
                "frames": 45, "hours": 0.0125, "usable_hours": {"ok": 0.0125, "ok_warn": 0.0125}, "ok": 1,
                "failed": 1}
    card = dataset_card_markdown(manifest, [("02", "pair", summary)])
    assert "45 frames, 0.0125 hours" in card and "| 02 | pair | - | ok | - | 45 | 2 |" in card
    assert "| b1 | pair | - | failed | fit: diverged |" in card and "**Usable hours:** 0.0125 (verdict ok)" in card
    assert "CC0" in card and "`joints3d`" in card and "Licence" in card


@pytest.fixture(scope="module")
def dataset_root(stage_files, tmp_path_factory):
    """A dataset of two bouts (one named "02") with every table kind the stage files give."""
    root = tmp_path_factory.mktemp("dataset")
    for bout_id in ("b1", "02"):
        _write_pair(root, _sources(stage_files), {**FILL, "bout": bout_id}, HASHES)
    (root / "README.md").write_text("# card\n")  # the card, index and manifest sit beside the tables
    (root / "manifest.json").write_text("{}")
    (root / "index.html").write_text("<html></html>")
    return root


DATASET_TABLES = ("keypoints2d", "association", "joints3d", "gt_smpl", "gt_joints3d")


@pytest.mark.parametrize("kind", DATASET_TABLES)
def test_pyarrow_reads_each_table_as_it_is(dataset_root, stage_files, kind):
    table = ds.dataset(str(dataset_root / kind), partitioning="hive").to_table()
    rows = sum(pq.read_metadata(p).num_rows for p in stage_files[kind])
    assert table.num_rows == 2 * rows
    assert {"bout", "camset"} <= set(table.column_names)
    assert set(table["bout"].to_pylist()) == {"b1", "02"}  # (inferred as strings: "b1" is not a number)
    assert open_dataset_table(dataset_root, kind).to_table()["bout"].to_pylist().count("02") == rows


@pytest.mark.parametrize("kind", DATASET_TABLES)
def test_duckdb_reads_each_table_as_it_is(dataset_root, stage_files, kind):
    duckdb = pytest.importorskip("duckdb", reason="duckdb is in envs/test.txt")
    glob = str(dataset_root / kind / "**" / "*.parquet")
    con = duckdb.connect()
    per_bout = dict(con.execute(f"SELECT CAST(bout AS VARCHAR), count(*) FROM read_parquet('{glob}', "
                                f"hive_partitioning=true, hive_types={{'bout': VARCHAR, 'camset': VARCHAR}}) "
                                f"GROUP BY bout").fetchall())
    rows = sum(pq.read_metadata(p).num_rows for p in stage_files[kind])
    assert per_bout == {"b1": rows, "02": rows}
    frames = con.execute(f"SELECT min(frame), max(frame) FROM read_parquet('{glob}', hive_partitioning=true)"
                         ).fetchone()
    expected = pq.read_table(stage_files[kind][0], columns=["frame"])["frame"].to_numpy()
    assert frames[0] <= expected.min() and frames[1] >= expected.max()


@pytest.mark.parametrize("kind", DATASET_TABLES)
def test_polars_reads_each_table_as_it_is(dataset_root, stage_files, kind):
    pl = pytest.importorskip("polars", reason="polars is in envs/test.txt")
    frame = pl.scan_parquet(str(dataset_root / kind / "**" / "*.parquet"), hive_partitioning=True,
                            hive_schema={"bout": pl.String, "camset": pl.String}).collect()
    rows = sum(pq.read_metadata(p).num_rows for p in stage_files[kind])
    assert frame.height == 2 * rows
    assert sorted(frame["bout"].unique().to_list()) == ["02", "b1"] and frame["camset"].unique().to_list() == ["pair"]


def test_a_failed_table_write_leaves_the_previous_file(stage_files, tmp_path):
    written = _write_pair(tmp_path, {"joints3d": stage_files["joints3d"]}, FILL, HASHES)
    before = written["joints3d"].read_bytes()
    table, meta = partition_table("joints3d", stage_files["joints3d"], FILL)  # the stage file lacks config_hash
    with pytest.raises(StageError, match="config_hash"):
        write_partition_table(written["joints3d"], "joints3d", table, meta)
    assert written["joints3d"].read_bytes() == before
    assert not [p for p in written["joints3d"].parent.iterdir() if p.name.startswith(".")]
    with pytest.raises(StageError, match="holds a 'joints3d' table, not 'association'"):
        partition_table("association", stage_files["joints3d"], FILL)


# --- workflow -----------------------------------------------------------------------------------------------------

@pytest.mark.slow
def test_export_and_dataset_rules_end_to_end(tiny_synthetic_bout, tmp_path):
    import yaml

    from conftest import run_snakemake
    from support import synthetic_bout_row, write_sheet

    write_sheet(tmp_path / "bouts.tsv", [synthetic_bout_row(tiny_synthetic_bout, "tiny", "all,pair")])
    config = {"bouts": str(tmp_path / "bouts.tsv"), "camera_sets": {"all": [], "pair": ["cam01", "cam02"]},
              "synthetic": {}}
    (tmp_path / "config.yaml").write_text(yaml.safe_dump(config))
    run_snakemake(tmp_path)

    root = tmp_path / "results" / "dataset"
    joints = open_dataset_table(root, "joints3d").to_table()
    assert set(joints["camset"].to_pylist()) == {"all", "pair"}
    assert sorted(p.name for p in root.iterdir() if p.is_file()) == ["README.md", "index.html", "manifest.json"]
    kinds = {"keypoints2d", "association", "joints3d", "smpl_fit", "gt_smpl", "gt_joints3d"}
    assert {p.name for p in root.iterdir() if p.is_dir()} == kinds | {"physics"}
    for camset in ("all", "pair"):
        assert {k for k in kinds | {"physics"} if partition_path(root, k, "tiny", camset).is_file()} == (
            kinds | {"physics"} if camset == "all" else kinds)  # physics only where it runs
        for kind in kinds:
            validate_table(partition_path(root, kind, "tiny", camset))
        exported = tmp_path / "results" / "export" / "tiny" / camset
        summary = json.loads((exported / "export.json").read_text())
        physics = ["_physics"] if camset == "all" else []  # physics runs on config physics_camsets (default: all)
        assert summary["smpl_source"] == "fit"
        assert summary["files"]["usd"] == [f"tiny_{camset}{x}.usd" for x in ["", *physics]]
        for name in summary["files"]["usd"]:
            assert validation_errors(exported / name) == []
        _assert_usd_floor(exported, summary, tmp_path / "results" / "ground" / "tiny" / f"{camset}.json")
        assert sorted(p.name for p in exported.glob("*.npz")) == sorted(
            f"person{k}{x}_poses.npz" for k in (0, 1) for x in ["", *physics])
    # Physics lands in its camera sets' partitions, and its USD skeletons pose as the simulated joints.
    _assert_usd_joints_match(tmp_path / "results" / "export" / "tiny" / "all" / "tiny_all_physics.usd",
                             pq.read_table(partition_path(root, "physics", "tiny", "all")))
    qa = json.loads((tmp_path / "results" / "qa" / "tiny" / "all" / "metrics.json").read_text())["stages"]
    assert qa["physics"]["falls"] == 0 and "fit" in qa and "physics" not in json.loads(
        (tmp_path / "results" / "qa" / "tiny" / "pair" / "metrics.json").read_text())["stages"]
    card = (root / "README.md").read_text()
    sheet = str(tmp_path / "bouts.tsv")
    for camset in ("all", "pair"):  # listed with its sheet and its QA verdict (on a bout this small, often "fail")
        assert re.search(rf"\| tiny \| {camset} \| {re.escape(sheet)} \| (ok|warn|fail) \|", card), card
    manifest = json.loads((root / "manifest.json").read_text())
    frames = len(set(joints.filter(pa.compute.equal(joints["camset"], "all"))["frame"].to_pylist()))
    assert manifest["frames"] >= frames > 0 and manifest["hours"] > 0
    statuses = {e["camset"]: e["status"] for e in manifest["bouts"]}
    usable = manifest["usable_hours"]
    assert (usable["ok_warn"] > 0) == bool({"ok", "warn"} & set(statuses.values())), (statuses, usable)

    # Up to date afterwards: the partition and export directories do not look newer than what reads them. (By
    # modification times only: other stages' code may change under a shared tree while this test runs.)
    dry = run_snakemake(tmp_path, "-n", "--rerun-triggers", "mtime")
    assert "Nothing to be done" in dry.stdout + dry.stderr, dry.stdout[-3000:]


def _assert_usd_floor(exported: Path, summary: dict, ground_json: Path) -> None:
    """Where the ground stage ran (physics' camera sets), every USD of the pair has /Bout/Floor on its floor (the
    sheet's z = 0 here); elsewhere none."""
    from pxr import Usd, UsdGeom

    from ringcap.io.floor import read_floor_plane

    for name in summary["files"]["usd"]:
        stage = Usd.Stage.Open(str(exported / name))
        floor = stage.GetPrimAtPath("/Bout/Floor")
        assert floor.IsValid() == ground_json.is_file(), name
        if not ground_json.is_file():
            assert summary["floor"] is None
            continue
        normal, offset = read_floor_plane(ground_json)
        to_world = np.array(UsdGeom.Xformable(floor).ComputeLocalToWorldTransform(Usd.TimeCode.Default())).T
        on_floor = np.array([[0.0, 0.0, 0.0, 1.0], [1.0, 0.0, 0.0, 1.0], [0.0, 1.0, 0.0, 1.0]]) @ to_world.T
        np.testing.assert_allclose(on_floor[:, :3] @ normal + offset, 0.0, atol=1e-9)  # z = 0 there is the floor
        np.testing.assert_allclose(to_world[:3, 2], normal, atol=1e-9)  # and its z is the floor's up
        np.testing.assert_allclose(np.linalg.inv(to_world), summary["floor"]["world_to_floor"], atol=1e-9)


def _assert_usd_joints_match(path, physics_table) -> None:
    """Every boxer's USD skeleton joints equal the physics table's simulated SMPL24 joints (float32 storage)."""
    from pxr import Usd, UsdSkel

    stage = Usd.Stage.Open(str(path))
    cache = UsdSkel.Cache()
    person = physics_table["person_id"].to_numpy()
    frame = physics_table["frame"].to_numpy()
    simulated = gt.fixed_list_to_numpy(physics_table["smpl24_m"], (24, 3))
    for pid in np.unique(person):
        root = UsdSkel.Root(stage.GetPrimAtPath(f"/Bout/Boxers/person_{pid}"))
        cache.Populate(root, Usd.PrimDefaultPredicate)
        query = cache.GetSkelQuery(UsdSkel.Skeleton(root.GetPrim().GetChild("Skel")))
        for row in np.flatnonzero(person == pid)[::7]:
            world = np.array(query.ComputeJointSkelTransforms(Usd.TimeCode(float(frame[row]))))[:, 3, :3]
            np.testing.assert_allclose(world, simulated[row], atol=2e-5)


def test_physics_motion_comes_back_to_smpl_exactly_and_a_stale_result_is_refused(motions, body):
    from ringcap.export import smpl_motions_from_physics
    from ringcap.physics.humanoid import person_body
    from ringcap.physics.reference import SmplSequence, person_qpos

    rows = {"frame": [], "person_id": [], "qpos": [], "smpl24_m": []}
    for m in motions:
        seq = SmplSequence(m.frame, np.array([m.person_id]), m.betas[None], m.global_orient[None],
                           m.body_pose[None], m.transl[None])
        qpos = person_qpos(seq, 0, person_body(body, m.betas))
        rows["frame"] += list(m.frame)
        rows["person_id"] += [m.person_id] * m.n_frames
        rows["qpos"] += list(qpos)
        rows["smpl24_m"] += list(forward_numpy(body, m.betas, m.global_orient, m.body_pose, m.transl)[1]
                                 .reshape(-1, 72))
    table = pa.table({"frame": rows["frame"], "person_id": rows["person_id"],
                      "qpos": pa.array(rows["qpos"], pa.list_(pa.float64(), 70)),
                      "smpl24_m": pa.array(rows["smpl24_m"], pa.list_(pa.float64(), 72))})
    back = smpl_motions_from_physics(table, list(motions), body)
    for m, b in zip(motions, back):
        np.testing.assert_array_equal(b.frame, m.frame)
        # joints, not vertices: the humanoids weld the hands to the wrists, so hand rotations do not come back
        np.testing.assert_allclose(forward_numpy(body, b.betas, b.global_orient, b.body_pose, b.transl)[1],
                                   forward_numpy(body, m.betas, m.global_orient, m.body_pose, m.transl)[1],
                                   atol=1e-9)
    other_shapes = [type(m)(m.person_id, m.frame, m.betas + 0.5, m.global_orient, m.body_pose, m.transl)
                    for m in motions]
    with pytest.raises(StageError, match="other shapes than the fit"):
        smpl_motions_from_physics(table, other_shapes, body)


def test_smpl_source_choice():
    from ringcap.errors import ConfigError
    from ringcap.export.stage import choose_smpl_source

    assert choose_smpl_source("auto", True, "gt", "b", "all").fit_inputs == ["results/fit/b/all.parquet"]
    gt_choice = choose_smpl_source("auto", False, "res/gt", "b", "all")
    assert (gt_choice.path, gt_choice.source, gt_choice.fit_inputs) == ("res/gt/smpl.parquet", "ground_truth", [])
    assert choose_smpl_source("auto", False, None, "b", "all").source is None
    assert choose_smpl_source("none", True, "gt", "b", "all").path is None
    with pytest.raises(ConfigError, match="no fit stage"):
        choose_smpl_source("fit", False, "gt", "b", "all")
    with pytest.raises(ConfigError, match="has no ground truth"):
        choose_smpl_source("ground_truth", True, None, "b", "all")
