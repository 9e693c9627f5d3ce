"""ringcap.io.tables: one contract per table kind, which the writers follow and every reader goes through."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest

from ringcap.associate.result import Association
from ringcap.errors import StageError
from ringcap.fit.result import SMPLFit
from ringcap.io import tables
from ringcap.io.keypoints2d import Keypoints2D
from ringcap.track.table import Tracks
from ringcap.triangulate.stage import Joints3D, Source

CAMERAS = ("cam01", "cam02", "cam03")


def _joints3d() -> Joints3D:
    rng = np.random.default_rng(0)
    shape = (4, 2, 17)
    source = np.full(shape, Source.TRIANGULATED, np.int8)
    source[1, 1] = Source.MISSING  # person 1 absent from frame 11: no row
    views = rng.random(shape + (3,)) > 0.3
    return Joints3D(np.arange(10, 14), np.array([0, 3]), CAMERAS, rng.normal(size=shape + (3,)),
                    rng.random(shape) * 5, views, source)


def _smpl_fit(n_betas: int = 10) -> SMPLFit:
    rng = np.random.default_rng(1)
    t, p = 3, 2
    return SMPLFit(np.arange(t), np.array([0, 1]), rng.normal(size=(p, n_betas)), rng.normal(size=(t, p, 3)),
                   rng.normal(size=(t, p, 23, 3)), rng.normal(size=(t, p, 3)), rng.normal(size=(t, p, 24, 3)),
                   rng.normal(size=(t, p, 17, 3)))


def _keypoints() -> Keypoints2D:
    n = 6
    return Keypoints2D(np.arange(n) // 2, np.array(["cam01", "cam02"] * 3), np.zeros(n), np.ones((n, 17, 2)),
                       np.full((n, 17), 0.5), np.tile([0, 0, 10, 20], (n, 1)))


def test_every_writer_builds_the_contract_s_schema() -> None:
    assert _keypoints().to_table().schema == tables.KEYPOINTS2D_SCHEMA
    assoc = Association(np.array([0, 0]), np.array([0, 0]), np.array(["cam01", "cam02"]), np.array([0, 1]),
                        np.array([-1, -1]), np.array([2, 2]), np.array([1.0, 1.0]), np.array([2.0, 2.0]))
    assert assoc.to_table().schema == tables.ASSOCIATION_SCHEMA
    tracks = Tracks("cam01", np.array([0]), np.array([0]), np.array([0]), np.zeros((1, 4)), np.array([0.9]))
    assert tracks.to_table().schema == tables.TRACKS_SCHEMA
    assert _joints3d().to_table().schema.remove_metadata() == tables.JOINTS3D_SCHEMA
    assert _smpl_fit(10).to_table().schema == tables.smpl_fit_schema(10)
    from ringcap.physics.stage import PHYSICS_SCHEMA

    assert PHYSICS_SCHEMA is tables.PHYSICS_SCHEMA  # the physics stage builds its table with the contract's


@pytest.mark.parametrize("kind", ["keypoints2d", "joints3d", "smpl_fit", "tracks", "association"])
def test_load_returns_the_typed_object_of_each_kind(tmp_path: Path, kind: str) -> None:
    path = tmp_path / f"{kind}.parquet"
    if kind == "keypoints2d":
        tables.write(_keypoints().to_table(), path, kind)
        assert isinstance(tables.load(path, kind), Keypoints2D) and len(tables.load(path, kind)) == 6
    elif kind == "joints3d":
        joints = _joints3d()
        tables.write(joints.to_table(), path, kind, joints.table_metadata())
        back = tables.load(path, kind)
        assert isinstance(back, Joints3D) and back.cameras == CAMERAS
        np.testing.assert_array_equal(back.views_used, joints.views_used & (joints.source != Source.MISSING)
                                      .any(axis=-1)[..., None, None])
        np.testing.assert_allclose(back.points[joints.source != Source.MISSING],
                                   joints.points[joints.source != Source.MISSING], atol=1e-6)
        assert (back.source[1, 1] == Source.MISSING).all()
    elif kind == "smpl_fit":
        fit = _smpl_fit()
        tables.write(fit.to_table(), path, kind)
        back = tables.load(path, kind)
        assert isinstance(back, SMPLFit)
        np.testing.assert_allclose(back.body_pose, fit.body_pose, atol=1e-6)
    elif kind == "tracks":
        tracks = Tracks("cam01", np.array([0, 1]), np.array([2, 3]), np.array([0, 0]), np.ones((2, 4)),
                        np.array([0.9, 0.0]))
        tables.write(tracks.to_table(), path, kind, {"camera": "cam01"})
        back, meta = tables.load(path, kind)
        assert isinstance(back, Tracks) and back.camera == "cam01" and meta["kind"] == "tracks"
    else:
        assoc = Association(np.array([0]), np.array([1]), np.array(["cam01"]), np.array([0]), np.array([-1]),
                            np.array([1]), np.array([np.nan]), np.array([np.nan]))
        tables.write(assoc.to_table(), path, kind)
        assert isinstance(tables.load(path, kind), Association) and tables.load(path, kind).n_persons == 2


def test_read_names_the_file_and_the_problem(tmp_path: Path) -> None:
    path = tmp_path / "kp.parquet"
    tables.write(_keypoints().to_table(), path, "keypoints2d")
    table, meta = tables.read(path, "keypoints2d", columns=["frame"])
    assert table.column_names == ["frame"] and meta["kind"] == "keypoints2d"
    with pytest.raises(StageError, match=r"kp\.parquet.*holds a 'keypoints2d' table, not 'joints3d'"):
        tables.read(path, "joints3d")
    with pytest.raises(StageError, match="unknown table kind 'nonsense'"):
        tables.read(path, "nonsense")
    (tmp_path / "junk.parquet").write_text("not parquet")
    with pytest.raises(StageError, match=r"cannot read joints3d table .*junk\.parquet"):
        tables.read(tmp_path / "junk.parquet", "joints3d")
    table = _joints3d().to_table()
    bad = table.set_column(0, "frame", table["frame"].cast(pa.int64()))
    with pytest.raises(StageError, match="refusing to write a bad 'joints3d' table: column 'frame' has type int64"):
        tables.write(bad, tmp_path / "bad.parquet", "joints3d")
    assert not (tmp_path / "bad.parquet").exists()


def test_formats_doc_is_rendered_from_the_contract() -> None:
    doc = "intro\n" + tables.FORMATS_BEGIN + "stale\n" + tables.FORMATS_END + "\noutro\n"
    rendered = tables.render_formats_doc(doc)
    assert rendered.startswith("intro\n") and rendered.endswith("\noutro\n") and "stale" not in rendered
    for kind, spec in tables.TABLES.items():
        assert f"### `{kind}`: {spec.title}" in rendered
    assert tables.render_formats_doc(rendered) == rendered
    with pytest.raises(ValueError, match="lacks"):
        tables.render_formats_doc("no markers")
