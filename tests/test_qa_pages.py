"""QA pages: reading the stage tables back, flagged ranges, plots, overlays, the 3D view's data, the page sections
(each skipped when its input is absent) and the dataset index."""

from __future__ import annotations

import base64
import json
import re
from pathlib import Path

import cv2
import numpy as np
import pytest

from ringcap.associate import Association, write_association
from ringcap.cameras import Rig
from ringcap.errors import ConfigError
from ringcap.io.calibration import write_calibration
from ringcap.io.keypoints2d import Keypoints2D, boxes_from_keypoints, write_keypoints2d
from ringcap.io.parquet import write_table
from ringcap.io.video import iter_frames
from ringcap.qa.data import QAInputs, read_joints3d
from ringcap.qa.flags import FlaggedRange, flag_frames, runs
from ringcap.qa.overlays import Skeleton2D, choose_frames, draw_overlay, iter_camera_frames, read_camera_frames
from ringcap.qa.pages import IndexRow, render_dataset_index
from ringcap.qa.palette import hex_to_bgr, person_hex
from ringcap.qa.plots import NAN_RGB, heatmap_svg, pool_columns
from ringcap.qa.report import build_bout_qa
from ringcap.qa.sections import physics_before_after
from ringcap.qa.settings import QASettings
from ringcap.qa.viewer import MISSING_MM, encode_points_mm, viewer_html
from ringcap.triangulate.stage import Joints3D, Source, TriangulationSettings, triangulate_bout
from support import tiny_rig, write_video

FPS = 30.0
SKELETON_M = np.array([  # COCO17, standing, facing +Y
    [0.00, 0.08, 1.62], [0.04, 0.06, 1.66], [-0.04, 0.06, 1.66], [0.08, 0.00, 1.64], [-0.08, 0.00, 1.64],
    [0.20, 0.00, 1.42], [-0.20, 0.00, 1.42], [0.28, 0.10, 1.15], [-0.28, 0.10, 1.15], [0.22, 0.30, 1.25],
    [-0.22, 0.30, 1.25], [0.12, 0.00, 0.95], [-0.12, 0.00, 0.95], [0.13, 0.05, 0.50], [-0.13, 0.05, 0.50],
    [0.13, 0.00, 0.08], [-0.13, 0.00, 0.08]])
GAP = range(12, 16)  # frames where person 1 is seen by one camera only


def scene_truth(n_frames: int) -> np.ndarray:
    """(T, 2, 17, 3) m: two boxers circling each other 1.4 m apart."""
    out = np.zeros((n_frames, 2, 17, 3))
    for f in range(n_frames):
        a = 2 * np.pi * f / 60
        for p in range(2):
            centre = 0.7 * np.array([np.cos(a + p * np.pi), np.sin(a + p * np.pi), 0.0])
            out[f, p] = SKELETON_M + centre
    return out


def scene_keypoints(rig: Rig, n_frames: int, seed: int = 0) -> tuple[Keypoints2D, np.ndarray]:
    """Detections of the two boxers in every camera (person 1 in camera 0 only during GAP) and one stray per
    frame in the first camera; returns (keypoints, person of each row, -1 for strays)."""
    rng = np.random.default_rng(seed)
    truth = scene_truth(n_frames)
    frames, cams, xys, who = [], [], [], []
    for f in range(n_frames):
        for c, cam in enumerate(rig):
            for p in range(2):
                if p == 1 and f in GAP and c > 0:
                    continue
                frames.append(f), cams.append(cam.name), who.append(p)
                xys.append(cam.project(truth[f, p]) + rng.normal(0, 0.5, (17, 2)))
            if c == 0:
                frames.append(f), cams.append(cam.name), who.append(-1)
                xys.append(rng.uniform(10, 100, (17, 2)))
    xy = np.array(xys, np.float32)
    conf = np.full(xy.shape[:2], 0.9, np.float32)
    kp = Keypoints2D(np.array(frames), np.array(cams), np.full(len(frames), -1), xy, conf,
                     boxes_from_keypoints(xy, conf))
    return kp, np.array(who)


def association_of(kp: Keypoints2D, who: np.ndarray) -> Association:
    rows = np.flatnonzero(who >= 0)
    views = {(int(kp.frame[r]), int(who[r])): 0 for r in rows}
    for r in rows:
        views[(int(kp.frame[r]), int(who[r]))] += 1
    order = rows[np.lexsort((kp.camera[rows], who[rows], kp.frame[rows]))]
    nan = np.full(len(order), np.nan)
    return Association(kp.frame[order], who[order], kp.camera[order], order, kp.track_id[order],
                       [views[(int(kp.frame[r]), int(who[r]))] for r in order], nan, nan)


def write_qa_bout(root: Path, n_frames: int = 30, videos: bool = False, n_cameras: int = 3) -> QAInputs:
    """A triangulated tiny bout on disk (manifest, calibration, keypoints, association, joints)."""
    rig = tiny_rig(n_cameras)
    kp, who = scene_keypoints(rig, n_frames)
    assoc = association_of(kp, who)
    joints = triangulate_bout(kp, assoc, rig, TriangulationSettings(), fps_hz=FPS, bout="tiny")
    root.mkdir(parents=True, exist_ok=True)
    cams = {}
    for cam in rig:
        cams[cam.name] = {"width_px": cam.image_size[0], "height_px": cam.image_size[1], "offset_frames": 0}
        if videos:
            write_video(root / f"{cam.name}.mp4", cam, n_frames, FPS)
            cams[cam.name].update(video=str(root / f"{cam.name}.mp4"), frames=n_frames, codec="mp4v")
    manifest = {"bout": "tiny", "fps": FPS, "cameras": cams, "n_frames": n_frames, "first_frame": 0,
                "n_boxers": 2, "source2d": "keypoints"}
    (root / "manifest.json").write_text(json.dumps(manifest))
    write_calibration(rig, root / "calibration.json", "opencv_json")
    paths = []
    for cam in rig:
        paths.append(root / f"{cam.name}.parquet")
        write_keypoints2d(kp.for_camera(cam.name), paths[-1])
    write_association(assoc, root / "association.parquet")
    write_table(joints.to_table(), root / "joints.parquet", kind="joints3d", extra=joints.table_metadata())
    return QAInputs(root / "manifest.json", root / "calibration.json", paths, root / "association.parquet",
                    root / "joints.parquet", rig.names)


def build_page(inputs: QAInputs, settings: QASettings = QASettings(), stage_metrics: dict | None = None):
    paths = {}
    for stage, values in (stage_metrics or {}).items():
        paths[stage] = Path(inputs.manifest).parent / f"{stage}.metrics.json"
        paths[stage].write_text(json.dumps(values))
    return build_bout_qa("tiny", "all", inputs.manifest, paths, {}, inputs=inputs, settings=settings)


def hand_joints() -> Joints3D:
    """10 frames x 2 persons with chosen sources: person 1 missing in frames 3-4 and EKF-filled in 7-8; person 0
    has a reprojection error of 30 px in frame 5."""
    t, p = 10, 2
    points = np.broadcast_to(SKELETON_M, (t, p, 17, 3)).copy()
    source = np.full((t, p, 17), Source.TRIANGULATED, np.int8)
    views = np.ones((t, p, 17, 3), bool)
    err = np.full((t, p, 17), 1.0)
    source[3:5, 1] = Source.MISSING
    points[3:5, 1] = np.nan
    views[3:5, 1] = False
    err[3:5, 1] = np.nan
    source[7:9, 1] = Source.EKF
    views[7:9, 1] = False
    err[5, 0] = 30.0
    return Joints3D(np.arange(100, 100 + t), np.array([0, 1]), ("a", "b", "c"), points, err, views, source)


# --- tables -----------------------------------------------------------------------------------------------------

def test_read_joints3d_round_trips_the_triangulation_table(tmp_path: Path) -> None:
    j = hand_joints()
    write_table(j.to_table(), tmp_path / "j.parquet", kind="joints3d", extra=j.table_metadata())
    back = read_joints3d(tmp_path / "j.parquet")
    np.testing.assert_array_equal(back.frame, j.frame)
    np.testing.assert_array_equal(back.person_id, j.person_id)
    np.testing.assert_allclose(back.points, j.points, atol=1e-6)
    np.testing.assert_array_equal(back.source, j.source)
    np.testing.assert_array_equal(back.views_used, j.views_used)
    np.testing.assert_array_equal(np.isnan(back.reproj_error_px), np.isnan(j.reproj_error_px))
    assert back.cameras == ("a", "b", "c")
    write_table(j.to_table(), tmp_path / "k.parquet", kind="keypoints2d")
    with pytest.raises(Exception, match="not 'joints3d'"):
        read_joints3d(tmp_path / "k.parquet")


# --- flagged ranges ---------------------------------------------------------------------------------------------

def test_runs_merges_close_runs() -> None:
    mask = np.array([0, 1, 1, 0, 0, 1, 0, 1, 1, 1], bool)
    assert runs(mask) == [(1, 2), (5, 5), (7, 9)]
    assert runs(mask, merge_gap=1) == [(1, 2), (5, 9)]
    assert runs(np.zeros(4, bool)) == []


def test_flag_frames_names_missing_ekf_and_high_error_ranges() -> None:
    flagged = flag_frames(hand_joints(), QASettings(flag_merge_gap_frames=0), n_expected_persons=2)
    got = {(r.person_id, r.first, r.last, r.reason) for r in flagged}
    assert (1, 103, 104, "person missing") in got
    assert (None, 103, 104, "fewer than 2 persons found") in got
    assert (1, 107, 108, "EKF-filled joints") in got
    assert (0, 105, 105, "median reprojection error > 10 px") in got
    assert (1, 107, 108, "median joint seen by < 2 views") in got
    assert len(got) == 5, got
    assert [r.first for r in flagged] == sorted(r.first for r in flagged)
    assert FlaggedRange(0, 3, 7, "x").n_frames == 5


# --- plots ------------------------------------------------------------------------------------------------------

def _data_uris(text: str, kind: str = "png") -> list[np.ndarray]:
    out = []
    for b64 in re.findall(rf"data:image/{kind};base64,([A-Za-z0-9+/=]+)", text):
        out.append(cv2.imdecode(np.frombuffer(base64.b64decode(b64), np.uint8), cv2.IMREAD_COLOR))
    return out


def test_pool_columns_keeps_the_worst_frame() -> None:
    values = np.zeros((2, 1000))
    values[0, 537] = 9.0
    values[1] = np.nan
    pooled, first = pool_columns(values, 100)
    assert pooled.shape == (2, 100) and first[0] == 0 and first[-1] == 990
    assert pooled[0].max() == 9.0 and pooled[0, 53] == 9.0
    assert np.isnan(pooled[1]).all()


def test_heatmap_pixels_follow_the_values() -> None:
    values = np.full((3, 50), 1.0)
    values[1, 10] = np.nan
    values[2, 20] = 5.0
    svg = heatmap_svg(values, ["a", "b", "c"], np.arange(50), "t", unit="px", vmin=0.0, vmax=5.0)
    raster = _data_uris(svg)[0][..., ::-1]  # RGB; the first image is the heatmap, the second the colour key
    assert raster.shape == (3, 50, 3)
    assert tuple(raster[1, 10]) == NAN_RGB
    assert raster[2, 20, 1] > 200 and raster[2, 20, 2] < 80  # viridis top: yellow
    assert raster[0, 0, 2] > raster[0, 0, 1]  # low values: blue-purple
    assert ">c</text>" in svg and "px" in svg


# --- overlays ---------------------------------------------------------------------------------------------------

def test_overlay_draws_detections_in_person_colour_and_reprojections_rimmed() -> None:
    image = np.full((120, 160, 3), 40, np.uint8)
    xy = np.full((17, 2), np.nan)
    xy[0] = (40.0, 60.0)
    rep = np.full((17, 2), np.nan)
    rep[0] = (120.0, 60.0)
    out = draw_overlay(image, [Skeleton2D(1, xy)], [Skeleton2D(1, rep)], 320)
    assert out.shape == (240, 320, 3)
    assert np.abs(out[120, 80].astype(int) - hex_to_bgr(person_hex(1))).max() < 40
    ring = out[110:131, 230:251].reshape(-1, 3)
    assert (ring.min(axis=1) > 200).any() and (out[120, 240] == 40).all()  # white rim, hollow centre


def test_camera_frames_follow_the_offset_and_blank_without_video(tmp_path: Path) -> None:
    cam = tiny_rig(2)["cam01"]
    write_video(tmp_path / "v.mp4", cam, 8)
    video = {i: img for i, img in iter_frames(tmp_path / "v.mp4")}
    got = read_camera_frames(str(tmp_path / "v.mp4"), 2, [1, 2, 5], cam.image_size)
    assert (got[1] == 40).all()  # before the video starts
    np.testing.assert_array_equal(got[5], video[3])
    np.testing.assert_array_equal(got[2], video[0])
    blank = read_camera_frames(None, 0, [0], (64, 48))
    assert blank[0].shape == (48, 64, 3)
    # streamed (the scrubber's path): in frame order, one image at a time, past the video's end blank
    streamed = list(iter_camera_frames(str(tmp_path / "v.mp4"), 2, [9, 5, 1, 2, 12], cam.image_size))
    assert [f for f, _ in streamed] == [1, 2, 5, 9, 12]
    np.testing.assert_array_equal(streamed[2][1], video[3])
    np.testing.assert_array_equal(streamed[3][1], video[7])
    assert (streamed[0][1] == 40).all() and (streamed[4][1] == 40).all()  # before the video, after its 8 frames
    assert list(choose_frames(np.arange(10, 20), 3)) == [10, 14, 19]


# --- 3D view ----------------------------------------------------------------------------------------------------

def test_viewer_data_round_trip_and_subsampling() -> None:
    pts = np.zeros((10, 2, 17, 3))
    pts[..., 2] = 1.234
    pts[3, 1, 5] = np.nan
    raw = np.frombuffer(base64.b64decode(encode_points_mm(pts)), "<i2").reshape(pts.shape)
    assert raw[0, 0, 0, 2] == 1234 and (raw[3, 1, 5] == MISSING_MM).all() and raw[3, 1, 4, 2] == 1234
    html = viewer_html(np.arange(50, 60), [0, 1], pts, fps=30.0, max_frames=4)
    data = json.loads(re.search(r"<script type='application/json'>(.*?)</script>", html).group(1))
    assert data["stride"] == 3 and data["n_frames"] == 4 and data["first_frame"] == 50
    assert data["colours"] == [person_hex(0), person_hex(1)] and [5, 7] in data["bones"]


# --- the page ---------------------------------------------------------------------------------------------------

def test_bout_page_has_every_section_from_a_triangulated_bout(tmp_path: Path) -> None:
    inputs = write_qa_bout(tmp_path, n_frames=30)
    metrics, page = build_page(inputs, QASettings(overlay_frames=3),
                               {"triangulate": {"mpjpe_mm": 12.5}, "physics": {"penetration_max_mm_before": 30.0,
                                                                               "penetration_max_mm_after": 4.0}})
    assert metrics["stages"]["triangulate"]["mpjpe_mm"] == 12.5
    for title in ("Ingest", "Stage metrics", "Flagged frames", "Frames with reprojected skeletons",
                  "3D view (triangulated joints)", "Triangulation", "Association", "Physics: before and after"):
        assert f">{title}</h2>" in page, title
    before, scrubber = page.split(">Frame scrubber</h2>", 1)
    scrubber, after = scrubber.split("<section>", 1)
    overlays = _data_uris(before + after, "jpeg")
    assert len(overlays) == 3 * 3 and overlays[0].shape == (240, 320, 3)
    # The scrubber: 30 frames at 30 fps kept at 5 frames/s, per camera, the longer side 240 px.
    payload = json.loads(re.search(r"<script type='application/json'>(.*?)</script>", scrubber).group(1))
    assert payload["frames"] == [0, 6, 12, 18, 24] and sorted(payload["images"]) == ["cam01", "cam02", "cam03"]
    frames = _data_uris(scrubber, "jpeg")
    assert len(frames) == 3 * 5 and frames[0].shape == (180, 240, 3)
    # The person missing from two of three cameras in GAP is flagged (EKF/one view), with bout frame numbers.
    assert re.search(r"<tr data-frame='1[0-5]'><td>#1</td>", page)
    embedded = re.search(r"<script type='application/json' id='metrics'>(.*?)</script>", page).group(1)
    assert json.loads(embedded)["bout"] == "tiny"
    assert page.count("class='heatmap'") == 2 * 4  # two persons x (error, source, views, confidence)
    assert "ringcapSeek" in page  # the viewer script is inlined
    assert not re.search(r"(src|href)=['\"]?(https?:)?//", page) and "<script src" not in page  # offline


def test_sections_are_skipped_when_their_inputs_are_absent(tmp_path: Path) -> None:
    inputs = write_qa_bout(tmp_path, n_frames=12)
    _, page = build_bout_qa("tiny", "all", inputs.manifest, {}, {})
    assert ">Ingest</h2>" in page
    for title in ("Flagged frames", "3D view", "Triangulation", "Association", "Frames with", "Physics"):
        assert f">{title}" not in page, title
    _, page = build_bout_qa("tiny", "all", inputs.manifest, {}, {}, inputs=QAInputs(
        inputs.manifest, inputs.calibration, cameras=inputs.cameras),
        settings=QASettings(overlay_frames=2, scrubber_max_frames=0))
    assert ">Frames with reprojected skeletons</h2>" in page and len(_data_uris(page, "jpeg")) == 3 * 2
    assert ">Frame scrubber</h2>" not in page and ">Over time</h2>" not in page
    assert "blank frame" in page and ">3D view" not in page


def test_physics_before_after_pairs() -> None:
    assert physics_before_after({"a_mm_before": 1.0, "a_mm_after": 0.5, "b_after": 2, "seconds": 3}) == [
        ("a_mm", 1.0, 0.5), ("b", None, 2)]


def test_settings_are_checked() -> None:
    with pytest.raises(ConfigError, match="jpeg_quality"):
        QASettings(jpeg_quality=0)
    with pytest.raises(ConfigError, match="flag_reproj_error_px"):
        QASettings(flag_reproj_error_px=0.0)


def test_dataset_index_lists_failed_bouts_and_blank_metrics() -> None:
    rows = [IndexRow("a", "all", "ok", "", "../qa/a/all/index.html",
                     {"triangulate": {"mpjpe_mm": 20.0, "seconds": 1.5}, "ingest": {"n_frames": 30, "seconds": 0.5}}),
            IndexRow("b", "all", "failed", "ingest: bout 'b': camera 'cam02' video ...", None, {})]
    page = render_dataset_index(rows, {"frames": 30, "ok": 1, "failed": 1})
    assert page.count("class='failed'") == 1 and "camera &#x27;cam02&#x27; video" in page
    assert "<td class='num' data-value='2.0'>2</td>" in page  # total seconds of bout a
    assert "<td class='num' data-value=''>\u2014</td>" in page  # b has no mpjpe: blank sorts last


def test_a_bout_whose_export_failed_is_not_listed_ok(tmp_path) -> None:
    from ringcap.qa.dataset import collect_index_rows

    for bout in ("a", "b"):
        qa = tmp_path / "results" / "qa" / bout / "all"
        qa.mkdir(parents=True)
        (qa / "metrics.json").write_text('{"stages": {"ingest": {"n_frames": 3}}}')
    log = tmp_path / "logs" / "export" / "b" / "all.log"
    log.parent.mkdir(parents=True)
    log.write_text("2026-12-15 13:32:43,796 ERROR ringcap: StageError: bout 'b', camera set 'all': disk full\n")
    rows = {r.bout: r for r in collect_index_rows([("a", "all"), ("b", "all")], tmp_path / "results",
                                                  tmp_path / "logs")}
    assert rows["a"].status == "ok"
    assert rows["b"].status == "failed" and "export: StageError" in rows["b"].reason and "disk full" in rows["b"].reason
    assert rows["b"].page is not None  # its QA page stays linked


def test_ground_truth_contact_sheet_draws_each_camera(tiny_synthetic_bout) -> None:
    import pyarrow.parquet as pq

    from ringcap.io.calibration import read_calibration
    from ringcap.qa.data import BoutData
    from ringcap.qa.sections import ground_truth_section

    rig = read_calibration(tiny_synthetic_bout / "calibration.toml", "toml")
    truth = pq.read_table(tiny_synthetic_bout / "ground_truth" / "keypoints2d.parquet",
                          columns=["bout_frame", "camera", "person", "x_px", "y_px"])
    manifest = {"cameras": {c.name: {"video": str(tiny_synthetic_bout / "videos" / f"{c.name}.mp4")} for c in rig}}
    data = BoutData("tiny", "all", manifest, rig, ground_truth_2d=truth)
    section = ground_truth_section(data, QASettings(overlay_frames=3))
    assert section is not None and section.body_html.count("<h3>") == len(rig)
    assert section.body_html.count("data:image/jpeg;base64,") == 3 * len(rig)
    assert "no video" not in section.body_html
    assert ground_truth_section(BoutData("tiny", "all", manifest, rig), QASettings()) is None
