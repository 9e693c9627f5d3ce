"""Tracking: ids survive crossings, clinches and full occlusion; the tracks table; undecodable frames."""

import numpy as np
import pytest

from ringcap.errors import StageError
from ringcap.track import Tracker, TrackerSettings, Tracks, read_tracks
from ringcap.track.frames import video_frames
from ringcap.track.kalman import BoxKalman
from ringcap.track.table import KIND

RED, BLUE = (40, 40, 200), (200, 60, 30)  # BGR trunks


def _scene(n_frames: int = 150):
    """Two 'boxers' (skin-coloured bodies with red / blue trunks) that approach, clinch (boxes overlapping by half,
    drifting together for 30 frames), swap sides through each other and separate, then cross back. Person 0 is
    drawn in front; person 1 goes undetected while less than 30 % of it shows (as a detector would)."""
    rng = np.random.default_rng(0)
    t = np.arange(n_frames)
    x0 = np.interp(t, [0, 40, 70, 85, 110, 149], [80, 150, 170, 200, 230, 110])
    x1 = np.interp(t, [0, 40, 70, 85, 110, 149], [260, 170, 190, 180, 130, 250])
    frames, boxes, seen = [], [], []
    for i in range(n_frames):
        img = np.full((240, 320, 3), 90, np.uint8)
        bx = []
        for x, colour in ((x1[i], BLUE), (x0[i], RED)):  # person 0 drawn last: in front
            img[60:200, int(x - 20):int(x + 20)] = (120, 150, 200)  # skin
            img[130:160, int(x - 20):int(x + 20)] = colour  # trunks
            bx.append(np.array([x - 20, 60, x + 20, 200]) + rng.normal(0, 1.0, 4))
        boxes.append(bx[::-1])  # row 0 = person 0
        seen.append(abs(x0[i] - x1[i]) >= 0.3 * 40)
        frames.append(img)
    return frames, np.array(boxes), np.array(seen)


def _run(frames, boxes, seen, settings=TrackerSettings()):
    tracker = Tracker(settings, max_tracks=2)
    out = np.full((len(frames), 2), -1)
    for i, (img, b) in enumerate(zip(frames, boxes)):
        persons = [0, 1] if seen[i] else [0]
        order = persons[::-1] if i % 2 else persons  # detection order must not matter
        ids = tracker.update(i, img, b[order], np.full(len(order), 0.9)).ids
        for p, tid in zip(order, ids):
            out[i, p] = tid
    return out


def test_ids_hold_through_clinch_crossing_and_full_occlusion():
    frames, boxes, seen = _scene()
    assert (~seen).sum() >= 5  # person 1 really disappears behind person 0 for a while
    ids = _run(frames, boxes, seen)
    start = ids[5]
    assert start[0] >= 0 and start[1] >= 0 and start[0] != start[1]
    for i in range(5, len(frames)):
        assert ids[i, 0] == start[0], f"person 0 changed id at frame {i}"
        assert ids[i, 1] == (start[1] if seen[i] else -1), f"person 1 has id {ids[i, 1]} at frame {i}"


def test_a_hidden_person_is_carried_on_its_prediction_and_a_lost_one_is_not():
    from ringcap.eval.tracking import box_iou

    frames, boxes, seen = _scene()
    tracker = Tracker(TrackerSettings(), max_tracks=2)
    carried_iou, hidden_frames = [], 0
    for i, (img, b) in enumerate(zip(frames, boxes)):
        out = tracker.update(i, img, b if seen[i] else b[:1], np.full(2 if seen[i] else 1, 0.9))
        if i == 5:
            id1 = out.ids[1]
        if i > 5 and not seen[i]:
            # Where the prediction has closed up on the visible person's box (IoU > DUPLICATE_IOU) it would repeat
            # his: not reported.
            if len(out.carried_ids) == 0:
                assert box_iou(b[:1], b[1:])[0, 0] > 0.5, f"frame {i}: carried box dropped"
                continue
            hidden_frames += 1
            assert list(out.carried_ids) == [id1], f"frame {i}: the hidden person's id is not carried"
            carried_iou.append(box_iou(out.carried_boxes, b[1:])[0, 0])
        elif i > 5:
            assert len(out.carried_ids) == 0
    assert hidden_frames >= 3 and min(carried_iou) > 0.5  # the prediction follows the hidden person
    # A person who leaves the view (no detection covers his prediction) is lost, not carried.
    tracker = Tracker(TrackerSettings(), max_tracks=2)
    for i in range(10):
        tracker.update(i, frames[0], boxes[0], np.full(2, 0.9))
    out = tracker.update(10, frames[0], boxes[0][:1], np.full(1, 0.9))
    assert len(out.carried_ids) == 0


def _bounce(n_frames: int = 40):
    """Both persons rush together (9 px/frame), stop 16 px apart (boxes overlapping 60 %) and bounce back."""
    t = np.arange(n_frames)
    x0 = np.interp(t, [0, 10, 20, 39], [60, 150, 60, 60])
    x1 = np.interp(t, [0, 10, 20, 39], [240, 166, 240, 240])
    frames, boxes = [], []
    for i in range(n_frames):
        img = np.full((240, 320, 3), 90, np.uint8)
        for x, colour in ((x1[i], BLUE), (x0[i], RED)):
            img[60:200, int(x - 20):int(x + 20)] = (120, 150, 200)
            img[130:160, int(x - 20):int(x + 20)] = colour
        frames.append(img)
        boxes.append([[x0[i] - 20, 60, x0[i] + 20, 200], [x1[i] - 20, 60, x1[i] + 20, 200]])
    return frames, np.array(boxes, np.float64), np.ones(n_frames, bool)


def test_appearance_memory_keeps_ids_where_motion_alone_swaps_them():
    frames, boxes, seen = _bounce()
    with_appearance = _run(frames, boxes, seen)
    assert (with_appearance[5:] == with_appearance[5]).all()
    motion_only = _run(frames, boxes, seen, settings=TrackerSettings(
        appearance_weight=0.0, max_appearance_distance=1.0, reid_distance=1.0))
    assert (motion_only[5] == with_appearance[5]).all()
    assert (motion_only[-1] == motion_only[5][::-1]).all()  # the Kalman's momentum carried the ids across


def test_kalman_predicts_constant_motion():
    k = BoxKalman(np.array([0.0, 0.0, 10.0, 20.0]))
    for i in range(1, 10):
        k.predict()
        k.update(np.array([2.0 * i, 0.0, 10.0 + 2.0 * i, 20.0]))
    np.testing.assert_allclose(k.predict(), [20, 0, 30, 20], atol=0.5)


def test_tracks_table_round_trip(tmp_path):
    from ringcap.io.parquet import write_table

    tr = Tracks("cam01", np.array([0, 0, 1]), np.array([3, 3, 4]), np.array([0, 1, 0]),
                np.arange(12, dtype=np.float32).reshape(3, 4), np.array([0.9, 0.8, 0.7], np.float32))
    write_table(tr.to_table(), tmp_path / "t.parquet", kind=KIND, extra={"camera": "cam01"})
    back, meta = read_tracks(tmp_path / "t.parquet")
    assert meta["camera"] == "cam01" and back.camera == "cam01"
    np.testing.assert_array_equal(back.bout_frame, [3, 3, 4])
    np.testing.assert_array_equal(back.box, tr.box)
    with pytest.raises(StageError, match="not 'tracks'"):
        write_table(tr.to_table(), tmp_path / "u.parquet", kind="other")
        read_tracks(tmp_path / "u.parquet")


def test_undecodable_frames_are_skipped_and_too_many_fail(tmp_path):
    import cv2

    path = tmp_path / "v.avi"
    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 30, (64, 48))
    for i in range(12):
        w.write(np.full((48, 64, 3), i * 10, np.uint8))
    w.release()
    data = bytearray(path.read_bytes())
    # Corrupt the JPEG of frame 5: overwrite its start-of-image marker and the bytes after it.
    starts = [i for i in range(len(data) - 1) if data[i] == 0xFF and data[i + 1] == 0xD8]
    data[starts[5]:starts[5] + 200] = b"\x00" * 200
    path.write_bytes(bytes(data))
    got = list(video_frames(path, "camX", 12, max_bad_frames=3))
    assert [i for i, _ in got] == list(range(12))
    assert sum(img is None for _, img in got) <= 1  # the codec may conceal the damage; it never stops the reader
    assert all(img.shape == (48, 64, 3) for _, img in got if img is not None)
    with pytest.raises(Exception, match="camX"):
        list(video_frames(tmp_path / "missing.avi", "camX"))


@pytest.fixture(scope="module")
def small_bout(tmp_path_factory):
    """A short synthetic bout at the demo resolution (2 cameras, 640x480, 30 frames)."""
    from ringcap.synth import SynthSettings, synthesize_bout

    out = tmp_path_factory.mktemp("synth") / "trk"
    synthesize_bout(SynthSettings("trk", seed=4545, seconds=1.0, fps=30, n_cameras=2), out)
    return out


def _blank_stretch(src, dst, blank: range):
    """Copy a video, replacing the frames in ``blank`` by an empty dark image (a camera that sees nobody)."""
    import cv2

    from ringcap.io.video import iter_frames

    w = None
    for i, img in iter_frames(src):
        if w is None:
            w = cv2.VideoWriter(str(dst), cv2.VideoWriter_fourcc(*"mp4v"), 30, (img.shape[1], img.shape[0]))
        w.write(np.full_like(img, 20) if i in blank else img)
    w.release()


def test_track_camera_on_synthetic_video_with_an_empty_stretch(small_bout, tmp_path):
    from ringcap.detect import DetectorSettings
    from ringcap.io.ground_truth import KIND_KEYPOINTS2D, read_ground_truth
    from ringcap.track import TrackStageSettings, track_camera, track_metrics

    settings = TrackStageSettings(detector=DetectorSettings(threads=1))
    gt = read_ground_truth(small_bout / "ground_truth" / "keypoints2d.parquet", KIND_KEYPOINTS2D)
    tracks, info = track_camera(small_bout / "videos" / "cam01.mp4", "cam01", settings, frame_offset=2,
                                n_persons=2)
    assert info["n_frames"] == 30 and info["bad_frames"] == []
    assert set(tracks.track_id.tolist()) == {0, 1}
    np.testing.assert_array_equal(tracks.bout_frame, tracks.frame + 2)
    m = track_metrics(tracks, gt, 30.0, info["n_frames"])
    assert m["idf1"] >= 0.85 and m["id_switches"] == 0, m

    video = tmp_path / "cam01.mp4"
    _blank_stretch(small_bout / "videos" / "cam01.mp4", video, range(10, 18))
    gapped, info = track_camera(video, "cam01", settings, n_persons=2)
    assert [10, 17] in info["empty_spans"]
    assert not np.isin(gapped.frame, np.arange(10, 18)).any()
    # The same two ids before and after the gap, each on the same person (appearance re-identification).
    before, after = gapped.frame < 10, gapped.frame >= 18
    assert set(gapped.track_id[before].tolist()) == set(gapped.track_id[after].tolist()) == {0, 1}
    m_gap = track_metrics(gapped, gt, 30.0, info["n_frames"])
    assert m_gap["id_switches"] == 0, m_gap
    with pytest.raises(StageError, match=r"camera 'cam01'.*no person detected in frames 10\.\.17"):
        track_camera(video, "cam01", TrackStageSettings(detector=DetectorSettings(threads=1), max_empty_s=0.2),
                     n_persons=2)


def _mjpg(path, n_frames: int = 12):
    import cv2

    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 30, (64, 48))
    for i in range(n_frames):
        w.write(np.full((48, 64, 3), i * 10, np.uint8))
    w.release()


def test_a_video_that_stops_decoding_mid_way_fails_its_camera_naming_bout_and_camera(tmp_path):
    """Frames past the middle do not decode (the file is cut): beyond ``max_bad_frames`` the track and pose2d
    stages fail with a StageError naming bout and camera, instead of returning a silently short table."""
    from ringcap.detect import DetectorSettings
    from ringcap.pose2d import PoseSettings, pose_camera
    from ringcap.track import TrackStageSettings, track_camera

    path = tmp_path / "cut.avi"
    _mjpg(path, 24)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    settings = TrackStageSettings(detector=DetectorSettings(threads=1), max_bad_frames=3)
    with pytest.raises(StageError, match=r"bout 'b1', camera 'camX'.*(do not decode|cannot be opened)"):
        track_camera(path, "camX", settings, n_frames=24, n_persons=2, bout="b1")
    tracks = Tracks("camX", np.arange(24), np.arange(24), np.zeros(24, np.int64),
                    np.tile(np.array([[4, 4, 40, 44]], np.float32), (24, 1)), np.ones(24, np.float32))
    with pytest.raises(StageError, match=r"bout 'b1', camera 'camX'"):
        pose_camera(path, tracks, PoseSettings(threads=1), n_frames=24, max_bad_frames=3, bout="b1")


def test_a_camera_without_any_track_gives_an_empty_keypoint_table(tmp_path):
    from ringcap.pose2d import PoseSettings, pose_camera

    path = tmp_path / "v.avi"
    _mjpg(path)
    empty = Tracks("camX", np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0, np.int64),
                   np.zeros((0, 4), np.float32), np.zeros(0, np.float32))
    kp = pose_camera(path, empty, PoseSettings(threads=1), n_frames=12)
    assert len(kp) == 0 and kp.xy.shape[1:] == (17, 2)


def test_qa_strip_draws_boxes_and_keypoints_in_the_track_colour():
    from ringcap.qa.overlays import draw_tracked
    from ringcap.qa.palette import hex_to_bgr, person_hex

    image = np.zeros((240, 320, 3), np.uint8)
    xy = np.full((1, 17, 2), np.nan)
    xy[0, 0] = [160, 60]
    out = draw_tracked(image, np.array([[100, 40, 220, 200]], np.float32), np.array([3]), xy, 320)
    colour = np.array(hex_to_bgr(person_hex(3)))
    assert np.abs(out[120, 100].astype(int) - colour).max() < 40  # left edge of the box
    assert np.abs(out[60, 160].astype(int) - colour).max() < 40  # the keypoint
    assert out[120, 160].max() == 0  # inside the box: untouched


def _identity_rows(n_frames: int = 80, gap_px: float = 60.0):
    """Two persons side by side (centres ``gap_px`` apart, boxes 100 px tall) with distinct colour histograms."""
    red, blue = np.zeros(19), np.zeros(19)
    red[[0, 1]], red[18] = (0.3, 0.2), 0.5  # red trunks + neutral
    blue[[12, 13]], blue[18] = (0.3, 0.2), 0.5
    frame = np.repeat(np.arange(n_frames), 2)
    person = np.tile([0, 1], n_frames)
    x = np.where(person == 0, 100.0, 100.0 + gap_px) + 0.5 * frame
    box = np.stack([x - 20, np.full_like(x, 50), x + 20, np.full_like(x, 150)], axis=1)
    hist = np.where(person[:, None] == 0, red, blue)
    return frame, person, box, hist


def test_identity_smoothing_undoes_a_lasting_swap_and_a_flip_and_keeps_a_clean_labelling():
    from ringcap.track.identity import IdentitySettings, smooth_identities

    frame, person, box, hist = _identity_rows()
    settings = IdentitySettings()
    # A clean labelling stays as it is.
    np.testing.assert_array_equal(smooth_identities(frame, person + 5, box, hist, settings), person + 5)
    # The tracker swapped the ids at frame 40 for good (boxes 60 px apart: the swap is a jump of 0.6 heights).
    swapped = np.where(frame >= 40, 1 - person, person)
    out = smooth_identities(frame, swapped, box, hist, settings)
    assert (out[person == 0] == out[person == 0][0]).all() and (out[person == 1] == out[person == 1][0]).all()
    assert out[0] != out[1]
    # A one-frame flip is undone by motion alone, even with no appearance evidence.
    flipped = np.where(frame == 30, 1 - person, person)
    no_colour = np.full_like(hist, np.nan)
    out = smooth_identities(frame, flipped, box, no_colour, settings)
    np.testing.assert_array_equal(out, person)
    # Switched off, nothing changes.
    np.testing.assert_array_equal(smooth_identities(frame, swapped, box, hist, IdentitySettings(enabled=False)),
                                  swapped)


def test_a_carried_box_over_the_boxer_in_front_leaves_his_appearance_evidence_intact():
    """Person 1 hides behind person 0 (frames 40-59); his carried box collapses onto person 0's, and the online
    tracker gives person 0's detection person 1's label meanwhile. Motion cannot tell the two labellings apart (both
    boxes sit in one place); the detection's colours must, though the carried box covers it."""
    from ringcap.track.identity import IdentitySettings, smooth_identities

    frame, person, box, hist = _identity_rows()
    hidden = (person == 1) & (frame >= 40) & (frame < 60)
    box[hidden] = box[(person == 0) & (frame >= 40) & (frame < 60)]
    hist[hidden] = np.nan
    online = np.where((frame >= 40) & (frame < 60), 1 - person, person)
    out = smooth_identities(frame, online, box, hist, IdentitySettings())
    detected0 = (person == 0)
    assert (out[detected0] == out[detected0][0]).all()
    assert (out[person == 1] != out[detected0][0]).all()


def test_hidden_gaps_are_interpolated_between_detections_where_the_box_lies_behind_another():
    from ringcap.track.gaps import fill_hidden_gaps

    n = 40
    f0 = np.arange(n)
    box0 = np.stack([np.full(n, 100.0), np.full(n, 50.0), np.full(n, 200.0), np.full(n, 250.0)], axis=1)
    # Person 1 detected at frames 0-9 and 30-39, moving right 1 px per frame; behind person 0 in between, where the
    # tracker carried him for frames 10-14 on a prediction that stops.
    f1 = np.r_[np.arange(10), np.arange(30, 40)]
    x1 = 120.0 + f1
    box1 = np.stack([x1, np.full_like(x1, 60.0), x1 + 60, np.full_like(x1, 240.0)], axis=1)
    carried_f = np.arange(10, 15)
    carried = np.tile([129.0, 60.0, 189.0, 240.0], (5, 1))
    frame = np.r_[f0, f1, carried_f]
    tid = np.r_[np.zeros(n), np.ones(len(f1)), np.ones(5)].astype(int)
    box = np.r_[box0, box1, carried]
    score = np.r_[np.full(n + len(f1), 0.9), np.zeros(5)]

    f, i, b, s = fill_hidden_gaps(frame, tid, box, score, max_gap_frames=30, hidden_ioa=0.5)
    one = i == 1
    np.testing.assert_array_equal(f[one], np.arange(40))  # the gap 10..29 filled, carried rows replaced
    np.testing.assert_allclose(b[one][:, 0], 120.0 + np.arange(40))  # linear between frames 9 and 30
    assert (s[one & (f >= 10) & (f < 30)] == 0).all() and (s[one & ((f < 10) | (f >= 30))] == 0.9).all()
    np.testing.assert_array_equal(f[i == 0], f0)
    assert (np.diff(f) >= 0).all()

    # A gap longer than max_gap_frames keeps the carried rows and gets nothing more.
    f, i, b, s = fill_hidden_gaps(frame, tid, box, score, max_gap_frames=20, hidden_ioa=0.5)
    np.testing.assert_array_equal(f[i == 1], np.r_[np.arange(15), np.arange(30, 40)])
    # Nobody in front (person 0 gone): an undetected person in the open is not filled in.
    alone = tid == 1
    f, i, b, s = fill_hidden_gaps(frame[alone], tid[alone], box[alone], score[alone], 30, 0.5)
    np.testing.assert_array_equal(f, np.r_[np.arange(10), np.arange(30, 40)])



def test_a_box_mostly_inside_another_does_not_teach_its_track_the_other_ones_colours(monkeypatch):
    """Person 1 walks behind person 0 and is still detected while his box lies 90 % inside person 0's: such a box
    shows both (box_histograms then takes the whole box). When person 1 is then hidden, person 0's box shows the
    same mix. Had the mix entered person 1's short-term memory, his id would take person 0's box (on a rendered
    referee bout it did: boxer IDF1 0.71 in one camera)."""
    import ringcap.track.tracker as tracker_module

    red, blue = np.zeros(19, np.float32), np.zeros(19, np.float32)
    red[0], blue[11] = 1.0, 1.0
    mixed = 0.5 * red + 0.5 * blue
    far, inside = np.array([200.0, 60, 240, 200]), np.array([104.0, 60, 144, 200])
    box0 = np.array([100.0, 60, 140, 200])
    phase: dict[str, np.ndarray] = {}
    monkeypatch.setattr(tracker_module, "box_histograms", lambda frame, boxes: phase["hists"][:len(boxes)])
    tracker = Tracker(TrackerSettings(), max_tracks=2)
    image = np.zeros((240, 320, 3), np.uint8)
    for i in range(10):  # apart
        phase["hists"] = np.stack([red, blue])
        ids = tracker.update(i, image, np.stack([box0, far + [-8.0 * i, 0, -8.0 * i, 0]]), np.full(2, 0.9)).ids
    id0 = int(ids[0])
    for i in range(10, 20):  # behind, still detected: his box shows both
        phase["hists"] = np.stack([red, mixed])
        tracker.update(i, image, np.stack([box0, inside]), np.full(2, 0.9))
    for i in range(20, 26):  # hidden: person 0's box shows the mix
        phase["hists"] = mixed[None]
        ids = tracker.update(i, image, box0[None], np.full(1, 0.9)).ids
        assert int(ids[0]) == id0, f"frame {i}: person 0's box went to id {ids[0]}"


def _ids_of_small_box_behind(monkeypatch, min_iou: float) -> set[int]:
    """Two boxers tracked; then boxer 1 goes undetected (merged into a clinch's box) while a far person's small box
    shows inside his predicted box (IoU 0.13) and looks like him (the appearance gate passes), reading 17 m from the
    ring's centre -> the ids that small box takes."""
    import ringcap.track.tracker as tracker_module

    red, blue = np.zeros(19, np.float32), np.zeros(19, np.float32)
    red[0], blue[11] = 1.0, 1.0
    phase: dict[str, np.ndarray] = {}
    monkeypatch.setattr(tracker_module, "box_histograms", lambda frame, boxes: phase["hists"][:len(boxes)])
    tracker = Tracker(TrackerSettings(min_iou=min_iou), max_tracks=3, ring_limit_m=4.0)
    image = np.zeros((240, 320, 3), np.uint8)
    box0, box1 = np.array([100.0, 60, 140, 200]), np.array([200.0, 60, 240, 200])
    small = np.array([205.0, 70, 225, 107])  # 20 x 37 px inside box1's 40 x 140: IoU 0.13
    for i in range(10):
        phase["hists"] = np.stack([red, blue])
        tracker.update(i, image, np.stack([box0, box1]), np.full(2, 0.9), np.array([1.0, 1.5]))
    taken = set()
    for i in range(10, 20):
        phase["hists"] = np.stack([red, blue])
        ids = tracker.update(i, image, np.stack([box0, small]), np.full(2, 0.9), np.array([1.0, 17.0])).ids
        taken.add(int(ids[1]))
    return taken


def test_a_far_persons_small_box_inside_a_boxers_predicted_box_does_not_take_his_id(monkeypatch):
    assert _ids_of_small_box_behind(monkeypatch, min_iou=0.05) == {1}  # the old gate: the boxer's id goes to him
    assert _ids_of_small_box_behind(monkeypatch, min_iou=TrackerSettings().min_iou) == {-1}
