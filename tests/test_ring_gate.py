"""The ring gate: a box places its person on the floor; people outside the ropes never take a ring id."""

import numpy as np
import pytest

from ringcap.cameras import Camera, Rig
from ringcap.errors import ConfigError
from ringcap.track import Tracker, TrackerSettings
from ringcap.track.ring_gate import RingGateSettings, RingReader, ring_gate, ring_reader
from ringcap.triangulate.ring import RoleSettings

HEIGHT_M = 1.7
FLOOR_Z_M = 0.6  # a canvas above the world's origin: the gate must not assume a floor


def _look_at(name: str, centre: np.ndarray, target: np.ndarray) -> Camera:
    forward = (target - centre) / np.linalg.norm(target - centre)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    R = np.stack([right, down, forward])
    K = np.array([[800.0, 0, 639.5], [0, 800.0, 359.5], [0, 0, 1]])
    return Camera(name, K, np.zeros(5), R, -R @ centre, (1280, 720))


def _rig() -> Rig:
    """Four cameras on a 6 m circle, 2.5 m above the canvas, aimed 1 m above its centre at (1, -2)."""
    ring = np.array([1.0, -2.0, FLOOR_Z_M + 1.0])
    cams = [_look_at(f"cam0{i + 1}", ring + [6 * np.cos(a), 6 * np.sin(a), 1.5], ring)
            for i, a in enumerate(np.linspace(0, 2 * np.pi, 4, endpoint=False))]
    return Rig(tuple(cams))


def _box(camera: Camera, feet: np.ndarray, height_m: float = HEIGHT_M) -> np.ndarray:
    """(4,) px the box of a standing person (a vertical segment, 0.5 m wide) whose feet are at ``feet``."""
    top = feet + [0, 0, height_m]
    px = camera.project(np.array([feet, top]))
    half = 0.25 * 800 / np.linalg.norm(camera.world_to_camera(feet[None])[0])
    return np.array([px[:, 0].mean() - half, px[1, 1], px[:, 0].mean() + half, px[0, 1]])


def test_a_box_places_its_person_and_a_cut_box_reads_farther():
    rig = _rig()
    gate = ring_gate(rig, "cam01", RoleSettings(ring_centre_m=(1.0, -2.0, FLOOR_Z_M)), RingGateSettings())
    assert gate is not None and gate.limit_m == pytest.approx(4.0)
    cam = rig["cam01"]
    for offset, expected in (((0.0, 0.0), 0.0), ((1.5, 1.0), np.hypot(1.5, 1.0)), ((-2.5, -1.0), np.hypot(2.5, 1))):
        feet = np.array([1.0 + offset[0], -2.0 + offset[1], FLOOR_Z_M])
        assert gate.distances(_box(cam, feet)[None])[0] == pytest.approx(expected, abs=0.05)
    # someone on the hall floor (1 m below the canvas) beyond the far ropes, his legs hidden by the platform
    feet = np.array([1.0 - 5.0, -2.0, FLOOR_Z_M - 1.0])
    box = _box(cam, feet)
    box[3] = cam.project(np.array([[1.0 - 3.5, -2.0, FLOOR_Z_M]]))[0, 1]  # the platform's edge cuts the box
    assert gate.distances(box[None])[0] > 6.0
    lying = np.array([500.0, 400.0, 700.0, 450.0])  # wider than tall: no distance read
    assert np.isnan(gate.distances(lying[None])[0])


def test_disabled_or_disagreeing_cameras():
    rig = _rig()
    assert ring_gate(rig, "cam01", RoleSettings(), RingGateSettings(enabled=False)) is None
    flipped = Rig(tuple(Camera(c.name, c.K, c.dist, np.diag([1.0, -1.0, -1.0]) @ c.R if i % 2 else c.R,
                               (np.diag([1.0, -1.0, -1.0]) @ c.R if i % 2 else c.R) @ -c.center, c.image_size)
                        for i, c in enumerate(rig)))
    with pytest.raises(ConfigError, match="upright"):
        ring_gate(flipped, "cam01", RoleSettings(), RingGateSettings())
    with pytest.raises(ConfigError, match="ring_gate"):
        RingGateSettings(window=0)


def _ids_of_outsider(gated: bool, outsider_feet=lambda i: np.array([1.0 - 5.5, -2.0 + 0.03 * i, FLOOR_Z_M]),
                     below_canvas_m: float | None = 0.5) -> tuple[set[int], int]:
    """Two boxers walk in the ring of cam01 while a third person stands beyond the ropes (by default 5.5 m from the
    centre, on the canvas's level); the sheet allows three ids (the boxers and a referee who is not in view) -> the
    ids given to the outsider's box, and how many tracks the tracker refused an id for standing outside."""
    rig = _rig()
    settings = RingGateSettings(below_canvas_m=below_canvas_m)
    gate = ring_gate(rig, "cam01", RoleSettings(ring_centre_m=(1.0, -2.0, FLOOR_Z_M)), settings)
    reader = ring_reader(gate, settings)
    assert gate is not None and reader is not None
    cam = rig["cam01"]
    tracker = Tracker(TrackerSettings(), max_tracks=3, ring_limit_m=gate.limit_m if gated else None)
    colours = ((40, 40, 200), (200, 60, 30), (30, 200, 30))
    outsider_ids = []
    for i in range(60):
        feet = [np.array([1.0 + 0.02 * i, -2.8, FLOOR_Z_M]), np.array([1.0 - 0.02 * i, -0.8, FLOOR_Z_M])]
        boxes = np.stack([_box(cam, f) for f in feet + ([outsider_feet(i)] if i >= 20 else [])])
        img = np.full((720, 1280, 3), 90, np.uint8)
        for b, colour in zip(boxes, colours):
            x0, y0, x1, y1 = b.astype(int)
            img[y0:y1, x0:x1] = (120, 150, 200)
            img[(y0 + y1) // 2:(y0 + y1) // 2 + (y1 - y0) // 3, x0:x1] = colour  # trunks
        reader.observe(boxes)
        out = tracker.update(i, img, boxes, np.full(len(boxes), 0.9), reader.distances(boxes) if gated else None)
        if i >= 5:
            assert out.ids[0] >= 0 and out.ids[1] >= 0 and out.ids[0] != out.ids[1]
        if i >= 25:
            outsider_ids.append(int(out.ids[2]))
    return set(outsider_ids), tracker.outside_tracks


def test_only_people_in_the_ring_take_the_ring_ids():
    assert _ids_of_outsider(gated=False) == ({2}, 0)  # without the gate he takes the referee's id
    assert _ids_of_outsider(gated=True) == ({-1}, 1)


def _on_the_hall_floor(i: int) -> np.ndarray:
    """A spectator 3.6 m from the ring's centre (inside the gate's 4 m) on the hall's floor, 1 m below the canvas,
    boxed whole, as a detector that draws him past the platform hiding his legs does."""
    return np.array([1.0 - 3.6, -2.0 + 0.01 * i, FLOOR_Z_M - 1.0])


def test_a_box_whose_feet_stand_below_the_canvas_reads_outside():
    rig = _rig()
    settings = RingGateSettings()
    gate = ring_gate(rig, "cam01", RoleSettings(ring_centre_m=(1.0, -2.0, FLOOR_Z_M)), settings)
    assert gate is not None
    reader = RingReader(gate, settings.below_canvas_m, canvas_samples=30)
    cam = rig["cam01"]
    spectator = _box(cam, _on_the_hall_floor(0))
    assert gate.distances(spectator[None])[0] == pytest.approx(3.6, abs=0.05)  # the distance alone: inside
    assert reader.distances(spectator[None])[0] == pytest.approx(3.6, abs=0.05)  # no canvas known yet
    assert reader.canvas_m is None
    reader.observe(spectator[None])
    for i in range(15):  # two boxers, 30 boxes
        reader.observe(np.stack([_box(cam, np.array([1.0 + 0.05 * i, -2.8, FLOOR_Z_M])),
                                   _box(cam, np.array([1.0, -0.8 - 0.05 * i, FLOOR_Z_M]))]))
    assert reader.canvas_m == pytest.approx(0.0, abs=0.03)  # the canvas at the centre's height (its z): the
    # spectator's box, one of 31 read inside, does not move the median
    boxer_crouching = _box(cam, np.array([1.5, -2.5, FLOOR_Z_M]), height_m=1.45)
    read = reader.distances(np.stack([spectator, boxer_crouching]))
    assert read[0] == np.inf and np.isfinite(read[1]) and read[1] < gate.limit_m
    assert reader.below_canvas == 1


def test_a_spectator_boxed_past_the_platform_takes_no_ring_id():
    assert _ids_of_outsider(gated=True, outsider_feet=_on_the_hall_floor, below_canvas_m=None) == ({2}, 0)
    assert _ids_of_outsider(gated=True, outsider_feet=_on_the_hall_floor) == ({-1}, 1)


def test_the_canvas_test_settings():
    with pytest.raises(ConfigError, match="below_canvas_m"):
        RingGateSettings(below_canvas_m=0.0)
    assert ring_reader(None, RingGateSettings()) is None


class _GivenBoxes:
    """A detector returning given (M, 4) px boxes frame after frame."""

    def __init__(self, boxes: list[np.ndarray]) -> None:
        self.boxes, self.next_frame = boxes, 0

    def detect(self, frame_bgr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        boxes = self.boxes[self.next_frame]
        self.next_frame += 1
        return boxes, np.full(len(boxes), 0.9)


def _spectator_rows(tmp_path, lookahead_frames: int, monkeypatch) -> int:
    """The track stage on 40 frames of cam01: two boxers and, from the first frame, the spectator on the hall floor
    boxed whole (3.6 m from the centre), the sheet allowing three ids -> rows of the tracks table on his box."""
    import cv2

    import ringcap.track.stage as stage
    from ringcap.track import TrackStageSettings, track_camera

    monkeypatch.setattr(stage, "CANVAS_LOOKAHEAD_FRAMES", lookahead_frames)
    rig = _rig()
    cam = rig["cam01"]
    settings = TrackStageSettings()
    gate = ring_gate(rig, "cam01", RoleSettings(ring_centre_m=(1.0, -2.0, FLOOR_Z_M)), settings.ring_gate)
    video = tmp_path / "cam01.mp4"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"mp4v"), 30, (1280, 720))
    boxes = []
    for i in range(40):
        feet = [np.array([1.0 + 0.02 * i, -2.8, FLOOR_Z_M]), np.array([1.0 - 0.02 * i, -0.8, FLOOR_Z_M]),
                _on_the_hall_floor(i)]
        frame_boxes = np.stack([_box(cam, f) for f in feet])
        img = np.full((720, 1280, 3), 90, np.uint8)
        for b, colour in zip(frame_boxes, ((40, 40, 200), (200, 60, 30), (30, 200, 30))):
            x0, y0, x1, y1 = b.astype(int)
            img[y0:y1, x0:x1] = (120, 150, 200)
            img[(y0 + y1) // 2:(y0 + y1) // 2 + (y1 - y0) // 3, x0:x1] = colour
        writer.write(img)
        boxes.append(frame_boxes)
    writer.release()
    tracks, _ = track_camera(video, "cam01", settings, n_persons=3, ring=gate, detector=_GivenBoxes(boxes))
    spectator = np.stack([b[2] for b in boxes])[tracks.frame]
    return int((np.abs(tracks.box - spectator).max(axis=1) < 2.0).sum())


def test_the_track_stage_judges_the_first_ids_with_the_canvas_known(tmp_path, monkeypatch):
    # without looking ahead the first frames are judged before the canvas is known: the spectator takes an id
    assert _spectator_rows(tmp_path, 0, monkeypatch) > 20
    assert _spectator_rows(tmp_path, 30, monkeypatch) == 0
