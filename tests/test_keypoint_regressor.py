"""A user's keypoint table (mesh vertices -> the 2D detector's keypoints) replaces the body model's COCO17 regressor:
.npy / .npz / scipy.sparse .npz, (17, V) COCO17 or (25, V) OpenPose BODY_25, validated with errors naming the file."""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np
import pytest
import scipy.sparse
import torch

from ringcap.body import BodyModelData, default_body_model_path, forward_numpy, load_body_model
from ringcap.body.keypoint_tables import load_keypoint_regressor
from ringcap.errors import ConfigError
from ringcap.fit import FitSettings
from ringcap.io.sheet import load_schema
from ringcap.joints import COCO17

torch.set_num_threads(1)
SCHEMA = load_schema(Path(__file__).resolve().parents[1] / "workflow" / "schemas" / "config.schema.yaml")
LEFT_HIP, RIGHT_HIP = COCO17.index("left_hip"), COCO17.index("right_hip")
# OpenPose BODY_25, written out here from OpenPose's documentation (independent of ringcap's own mapping).
BODY25 = ("nose", "neck", "right_shoulder", "right_elbow", "right_wrist", "left_shoulder", "left_elbow",
          "left_wrist", "mid_hip", "right_hip", "right_knee", "right_ankle", "left_hip", "left_knee", "left_ankle",
          "right_eye", "left_eye", "right_ear", "left_ear", "left_big_toe", "left_small_toe", "left_heel",
          "right_big_toe", "right_small_toe", "right_heel")
LAYOUTS = "(17, V) in COCO17 order or (25, V) in OpenPose BODY_25 order"


@pytest.fixture(scope="module")
def body() -> BodyModelData:
    return load_body_model()


def _moved_hips(body: BodyModelData) -> tuple[np.ndarray, tuple[int, int, int]]:
    """The model's own table with the left hip on one vertex in front of it and the right hip at 1.5 a - 0.5 b
    (a negative weight) of two vertices before and behind it, as a detector's hips sit forward of SMPL's."""
    table = body.coco_regressor.copy()
    rest = table @ body.v_template

    def nearest(point: np.ndarray) -> int:
        return int(np.argmin(np.linalg.norm(body.v_template - point, axis=1)))

    left = nearest(rest[LEFT_HIP] + [0.0, 0.0, 0.1])
    a, b = nearest(rest[RIGHT_HIP] + [0.0, 0.0, 0.1]), nearest(rest[RIGHT_HIP] - [0.0, 0.0, 0.1])
    table[LEFT_HIP] = 0.0
    table[LEFT_HIP, left] = 1.0
    table[RIGHT_HIP] = 0.0
    table[RIGHT_HIP, a], table[RIGHT_HIP, b] = 1.5, -0.5
    return table, (left, a, b)


def _save_npy(path: Path, table: np.ndarray) -> Path:
    np.save(path.with_suffix(".npy"), table)
    return path.with_suffix(".npy")


def _save_npz_key(path: Path, table: np.ndarray) -> Path:
    np.savez(path.with_suffix(".npz"), regressor=table, other=np.zeros(3))
    return path.with_suffix(".npz")


def _save_npz_single(path: Path, table: np.ndarray) -> Path:
    np.savez_compressed(path.with_suffix(".npz"), table)  # saved as arr_0
    return path.with_suffix(".npz")


def _save_npz_sparse(path: Path, table: np.ndarray) -> Path:
    scipy.sparse.save_npz(path.with_suffix(".npz"), scipy.sparse.csr_matrix(table))
    return path.with_suffix(".npz")


WRITERS: dict[str, Callable[[Path, np.ndarray], Path]] = {
    "npy": _save_npy, "npz_key": _save_npz_key, "npz_single": _save_npz_single, "npz_sparse": _save_npz_sparse}


@pytest.mark.parametrize("writer", WRITERS)
def test_coco17_table_replaces_the_model_keypoints(body: BodyModelData, tmp_path: Path, writer: str) -> None:
    table, (left, a, b) = _moved_hips(body)
    path = WRITERS[writer](tmp_path / "table", table)
    np.testing.assert_array_equal(load_keypoint_regressor(path, body.num_vertices), table)
    custom = load_body_model(keypoint_regressor=path)
    np.testing.assert_array_equal(custom.coco_regressor, table)
    for key in ("v_template", "shapedirs", "posedirs", "J_regressor", "weights", "parents", "faces"):
        np.testing.assert_array_equal(getattr(custom, key), getattr(body, key))
    assert (custom.name, custom.gender) == (body.name, body.gender)

    rng = np.random.default_rng(3)
    params = (rng.normal(size=(2, 10)), rng.normal(scale=0.6, size=(2, 3)), rng.normal(scale=0.35, size=(2, 23, 3)),
              rng.normal(size=(2, 3)))
    verts, joints, coco = forward_numpy(custom, *params)
    ref_verts, ref_joints, ref_coco = forward_numpy(body, *params)
    np.testing.assert_allclose(verts, ref_verts, atol=1e-12)
    np.testing.assert_allclose(joints, ref_joints, atol=1e-12)
    np.testing.assert_allclose(coco[:, LEFT_HIP], verts[:, left], atol=1e-9)
    np.testing.assert_allclose(coco[:, RIGHT_HIP], 1.5 * verts[:, a] - 0.5 * verts[:, b], atol=1e-9)
    others = [k for k in range(len(COCO17)) if k not in (LEFT_HIP, RIGHT_HIP)]
    np.testing.assert_allclose(coco[:, others], ref_coco[:, others], atol=1e-9)
    for k in (LEFT_HIP, RIGHT_HIP):  # the hips really moved
        assert np.linalg.norm(coco[:, k] - ref_coco[:, k], axis=-1).min() > 0.03


def test_body25_table_is_reordered_into_coco17(body: BodyModelData, tmp_path: Path) -> None:
    coco, _ = _moved_hips(body)
    rng = np.random.default_rng(5)
    table = rng.normal(size=(25, body.num_vertices))
    table /= table.sum(axis=1, keepdims=True)  # arbitrary points on the mesh (weights of either sign)
    for k, name in enumerate(COCO17):
        table[BODY25.index(name)] = coco[k]
    path = _save_npy(tmp_path / "J_regressor_body25", table)
    np.testing.assert_array_equal(load_keypoint_regressor(path, body.num_vertices), coco)
    # Rows COCO17 has no place for (neck, mid-hip, feet) are dropped unchecked.
    table[BODY25.index("neck")] *= 3.0
    table[BODY25.index("right_heel")] = np.nan
    with pytest.raises(ConfigError, match="NaN"):  # ... except for NaN / inf: a broken file, wherever it is
        load_keypoint_regressor(_save_npy(tmp_path / "nan_heel", table), body.num_vertices)
    table[BODY25.index("right_heel")] = 0.0
    np.testing.assert_array_equal(load_keypoint_regressor(_save_npy(tmp_path / "b", table), body.num_vertices), coco)


def _bad(body: BodyModelData, case: str, path: Path) -> Path:
    """Write the bad input ``case`` under ``path`` (stem) and return the file to load."""
    v = body.num_vertices
    good = body.coco_regressor.copy()
    if case == "missing":
        return path.with_suffix(".npy")
    if case == "suffix":
        path.with_suffix(".txt").write_text("1 2 3\n")
        return path.with_suffix(".txt")
    if case == "corrupt":
        path.with_suffix(".npy").write_bytes(b"not numpy at all")
        return path.with_suffix(".npy")
    if case == "corrupt_npz":
        path.with_suffix(".npz").write_bytes(b"not a zip")
        return path.with_suffix(".npz")
    if case == "truncated":
        np.save(path.with_suffix(".npy"), good)
        path.with_suffix(".npy").write_bytes(path.with_suffix(".npy").read_bytes()[:500])
        return path.with_suffix(".npy")
    if case == "object":
        np.save(path.with_suffix(".npy"), np.array([{"a": 1}], dtype=object), allow_pickle=True)
        return path.with_suffix(".npy")
    if case == "npz_no_key":
        np.savez(path.with_suffix(".npz"), a=good, b=good)
        return path.with_suffix(".npz")
    if case == "npz_empty":
        np.savez(path.with_suffix(".npz"))
        return path.with_suffix(".npz")
    arrays = {
        "rows": np.full((16, v), 1.0 / v), "ndim": np.full(v, 1.0 / v), "transposed": good.T.copy(),
        "vertices": np.full((17, v - 1), 1.0 / (v - 1)), "nan": good.copy(), "inf": good.copy(),
        "sum": good.copy(), "sum_body25": np.full((25, v), 1.0 / v),
    }
    arrays["nan"][3, 7] = np.nan
    arrays["inf"][0, 0] = np.inf
    arrays["sum"][LEFT_HIP] *= 1.01
    arrays["sum_body25"][BODY25.index("left_hip")] *= 0.99
    return _save_npy(path, arrays[case])


BAD_CASES = {
    "missing": "does not exist", "suffix": "unknown suffix '.txt'", "corrupt": "not a readable .npy",
    "corrupt_npz": "not a readable .npz", "truncated": "not a readable .npy",
    "object": "unreadable without pickle", "npz_no_key": "holds arrays ['a', 'b'], none named 'regressor'",
    "npz_empty": "holds no arrays", "rows": "shape (16, ", "ndim": "shape (",
    "transposed": "expected (17, V) or (25, V)",
    "vertices": "columns, but the body model has", "nan": "NaN or infinite", "inf": "NaN or infinite",
    "sum": "left_hip (row 11) sums to 1.01", "sum_body25": "left_hip (row 12) sums to 0.99",
}


@pytest.mark.parametrize("case", BAD_CASES)
def test_bad_tables_name_the_file_and_the_cause(body: BodyModelData, tmp_path: Path, case: str) -> None:
    path = _bad(body, case, tmp_path / f"table_{case}")
    for load in (lambda: load_keypoint_regressor(path, body.num_vertices),
                 lambda: load_body_model(keypoint_regressor=path)):
        with pytest.raises(ConfigError) as err:
            load()
        message = str(err.value)
        assert f"keypoint regressor file {path}:" in message
        assert BAD_CASES[case] in message
        assert LAYOUTS in message  # says what it reads


def _body25b(body: BodyModelData) -> np.ndarray:
    """A (25, V) OpenPose BODY_25B table (COCO17 order first, then neck, head top, feet): not BODY_25."""
    table = np.zeros((25, body.num_vertices))
    table[:, 0] = 1.0
    table[:17] = body.coco_regressor
    return table


def _swapped(body: BodyModelData) -> np.ndarray:
    from ringcap.joints import COCO17_FLIP

    return body.coco_regressor[list(COCO17_FLIP)]


@pytest.mark.parametrize(("make", "needle"), [
    (_body25b, "face keypoints are not all above the shoulders: its rows are not in COCO17 / BODY_25 order"),
    (_swapped, "left_eye is not left (+X) of right_eye: its rows are not in COCO17 / BODY_25 order (left and "
               "right swapped?)"),
], ids=["body25b", "left_right"])
def test_tables_in_another_order_are_refused_on_the_rest_mesh(body: BodyModelData, tmp_path: Path,
                                                               make: Callable[[BodyModelData], np.ndarray],
                                                               needle: str) -> None:
    path = _save_npy(tmp_path / "table", make(body))
    load_keypoint_regressor(path, body.num_vertices)  # well-formed: only the rest mesh shows the order is wrong
    with pytest.raises(ConfigError) as err:
        load_body_model(keypoint_regressor=path)
    assert f"keypoint regressor file {path}:" in str(err.value) and needle in str(err.value)


def test_default_is_null_and_keeps_the_model_regressor(body: BodyModelData) -> None:
    key = SCHEMA["properties"]["fit"]["properties"]["keypoint_regressor_path"]
    assert key["default"] is None and FitSettings().keypoint_regressor_path is None
    with np.load(default_body_model_path()) as npz:
        stored = npz["coco_regressor"].astype(np.float64)
    np.testing.assert_array_equal(load_body_model(keypoint_regressor=None).coco_regressor, stored)
    np.testing.assert_array_equal(body.coco_regressor, stored)


def test_negative_weights_reach_the_fit_body(body: BodyModelData, tmp_path: Path) -> None:
    from ringcap.fit.model import reduced_body

    table = body.coco_regressor.copy()
    nose_vertex = int(np.argmax(table[COCO17.index("nose")]))  # skinned to the head, which no hip weight is
    table[RIGHT_HIP] *= 1.1
    table[RIGHT_HIP, nose_vertex] -= 0.1  # 7 cm below the hip: a (keypoint, joint) pair of negative mass
    custom = load_body_model(keypoint_regressor=_save_npy(tmp_path / "table", table))
    fit_body = reduced_body(custom, 128, dtype=torch.float64)
    rng = np.random.default_rng(7)
    params = (rng.normal(size=(2, 10)), rng.normal(scale=0.6, size=(2, 3)), rng.normal(scale=0.35, size=(2, 23, 3)),
              rng.normal(size=(2, 3)))
    out = fit_body.model(*(torch.as_tensor(p) for p in params))
    np.testing.assert_allclose(out.coco17.numpy(), forward_numpy(custom, *params)[2], atol=1e-7)  # as the default table
