"""Frames with skeletons drawn on them: the 2D detections (filled, person colour) and the triangulated joints
reprojected through the calibration (hollow rings and dashed bones), per camera, as small JPEG data URIs."""

from __future__ import annotations

import base64
import html
from dataclasses import dataclass
from typing import Callable, Iterable, Iterator, Sequence

import cv2
import numpy as np

from ringcap.cameras import Camera
from ringcap.io.video import iter_frames
from ringcap.joints import COCO17_BONES
from ringcap.qa.palette import REPROJECTED_HEX, hex_to_bgr, person_hex

BLANK_GREY = 40  # background of a frame when the bout has no video


@dataclass(frozen=True)
class Skeleton2D:
    """One person's COCO17 joints in one image: xy (17, 2) distorted px (NaN absent), person_id (-1 unassigned)."""

    person_id: int
    xy: np.ndarray


def choose_frames(frames: np.ndarray, n: int) -> np.ndarray:
    """(F,) available frame indices -> up to ``n`` of them evenly spread, first and last included."""
    frames = np.unique(np.asarray(frames, dtype=np.int64))
    if n <= 0 or frames.size == 0:
        return frames[:0]
    if frames.size <= n:
        return frames
    return frames[np.round(np.linspace(0, frames.size - 1, n)).astype(int)]


def read_camera_frames(video: str | None, offset_frames: int, bout_frames: Iterable[int],
                       image_size: tuple[int, int], camera: str | None = None) -> dict[int, np.ndarray]:
    """Bout frame -> BGR image (H, W, 3) uint8 of one camera: the video frame ``f - offset`` where the video has
    it, else a blank image of the calibration's size (w, h) px (:func:`iter_camera_frames`, all held at once)."""
    return dict(iter_camera_frames(video, offset_frames, bout_frames, image_size, camera))


def iter_camera_frames(video: str | None, offset_frames: int, bout_frames: Iterable[int],
                       image_size: tuple[int, int], camera: str | None = None) -> Iterator[tuple[int, np.ndarray]]:
    """Yield ``(bout frame, BGR image (H, W, 3) uint8)`` of one camera in increasing frame order, one image at a
    time (a long bout's frames are never all in memory): the video frame ``f - offset`` where the video has it
    (decodable, of the calibration's size (w, h) px), else a blank image."""
    w, h = image_size
    order = sorted({int(f) for f in bout_frames})
    wanted = {f - offset_frames for f in order if f - offset_frames >= 0}
    decoded = iter_frames(video, camera, wanted) if video and wanted else iter(())
    current = next(decoded, None)
    for f in order:
        v = f - offset_frames
        while current is not None and current[0] < v:
            current = next(decoded, None)
        if current is not None and current[0] == v and current[1].shape[:2] == (h, w):
            yield f, current[1]
        else:
            yield f, np.full((h, w, 3), BLANK_GREY, np.uint8)


def _draw_bones(image: np.ndarray, xy: np.ndarray, colour: tuple[int, int, int], thickness: int,
                dashed: bool) -> None:
    for a, b in COCO17_BONES:
        if not (np.isfinite(xy[a]).all() and np.isfinite(xy[b]).all()):
            continue
        p, q = xy[a], xy[b]
        if not dashed:
            cv2.line(image, tuple(np.round(p).astype(int)), tuple(np.round(q).astype(int)), colour, thickness,
                     cv2.LINE_AA)
            continue
        n = max(int(np.linalg.norm(q - p) / 6.0), 1)
        ts = np.linspace(0.0, 1.0, 2 * n + 1)
        for t0, t1 in zip(ts[0::2], ts[1::2]):
            cv2.line(image, tuple(np.round(p + t0 * (q - p)).astype(int)),
                     tuple(np.round(p + t1 * (q - p)).astype(int)), colour, thickness, cv2.LINE_AA)


def _label(image: np.ndarray, xy: np.ndarray, text: str, colour: tuple[int, int, int], scale: float) -> None:
    ok = np.isfinite(xy).all(axis=1)
    if not ok.any():
        return
    x, y = np.nanmin(xy[ok, 0]), np.nanmin(xy[ok, 1])
    org = (int(np.clip(x, 0, image.shape[1] - 20)), int(np.clip(y - 6 * scale, 12 * scale, image.shape[0] - 2)))
    cv2.putText(image, text, org, cv2.FONT_HERSHEY_SIMPLEX, 0.45 * scale, (0, 0, 0), 3, cv2.LINE_AA)
    cv2.putText(image, text, org, cv2.FONT_HERSHEY_SIMPLEX, 0.45 * scale, colour, 1, cv2.LINE_AA)


def draw_overlay(image: np.ndarray, detections: Sequence[Skeleton2D], reprojections: Sequence[Skeleton2D],
                 width_px: int) -> np.ndarray:
    """BGR (H, W, 3) -> BGR (h, width_px, 3): the image scaled to ``width_px`` with detections drawn filled in the
    person's colour (grey when unassigned) and reprojections as white-rimmed hollow rings with dashed bones."""
    scale = width_px / image.shape[1]
    out = cv2.resize(image, (width_px, max(int(round(image.shape[0] * scale)), 1)), interpolation=cv2.INTER_AREA)
    size = max(out.shape[1] / 320.0, 1.0)
    radius, thick = max(int(round(2 * size)), 2), max(int(round(size)), 1)
    rim = hex_to_bgr(REPROJECTED_HEX)
    for det in detections:
        xy = det.xy * scale
        colour = hex_to_bgr(person_hex(det.person_id))
        _draw_bones(out, xy, colour, thick, dashed=False)
        for p in xy[np.isfinite(xy).all(axis=1)]:
            cv2.circle(out, tuple(np.round(p).astype(int)), radius, colour, -1, cv2.LINE_AA)
        _label(out, xy, f"#{det.person_id}" if det.person_id >= 0 else "?", colour, size)
    for rep in reprojections:
        xy = rep.xy * scale
        colour = hex_to_bgr(person_hex(rep.person_id))
        _draw_bones(out, xy, rim, thick, dashed=True)
        for p in xy[np.isfinite(xy).all(axis=1)]:
            c = tuple(np.round(p).astype(int))
            cv2.circle(out, c, radius + 2, rim, thick, cv2.LINE_AA)
            cv2.circle(out, c, radius + 1, colour, 1, cv2.LINE_AA)
    return out


def draw_tracked(image: np.ndarray, boxes: np.ndarray, track_ids: np.ndarray, xy: np.ndarray, width_px: int
                 ) -> np.ndarray:
    """BGR (H, W, 3) -> BGR (h, width_px, 3) with each tracked box (N, 4) px, its per-view track id (N,) and its
    keypoints (N, 17, 2) px drawn in the colour of the track id."""
    scale = width_px / image.shape[1]
    out = cv2.resize(image, (width_px, max(int(round(image.shape[0] * scale)), 1)), interpolation=cv2.INTER_AREA)
    size = max(out.shape[1] / 320.0, 1.0)
    radius, thick = max(int(round(2 * size)), 2), max(int(round(size)), 1)
    for box, tid, pts in zip(np.asarray(boxes, np.float64) * scale, track_ids, np.asarray(xy, np.float64) * scale):
        colour = hex_to_bgr(person_hex(int(tid)))
        if np.isfinite(box).all():
            cv2.rectangle(out, tuple(np.round(box[:2]).astype(int)), tuple(np.round(box[2:]).astype(int)), colour,
                          thick, cv2.LINE_AA)
            _label(out, box.reshape(2, 2), f"id {int(tid)}", colour, size)
        _draw_bones(out, pts, colour, thick, dashed=False)
        for q in pts[np.isfinite(pts).all(axis=1)]:
            cv2.circle(out, tuple(np.round(q).astype(int)), radius, colour, -1, cv2.LINE_AA)
    return out


def reproject(camera: Camera, person_ids: np.ndarray, points_m: np.ndarray) -> list[Skeleton2D]:
    """(P,) ids, (P, 17, 3) m world joints -> the skeletons in ``camera``'s distorted image, px."""
    xy = camera.project(points_m.reshape(-1, 3)).reshape(points_m.shape[:-1] + (2,))
    w, h = camera.image_size
    far = (np.abs(xy[..., 0] - w / 2) > 2 * w) | (np.abs(xy[..., 1] - h / 2) > 2 * h)  # keeps cv2 ints sane
    xy[far] = np.nan
    return [Skeleton2D(int(p), xy[i]) for i, p in enumerate(person_ids) if np.isfinite(xy[i]).any()]


def jpeg_data_uri(image: np.ndarray, quality: int) -> str:
    """BGR (H, W, 3) uint8 -> ``data:image/jpeg;base64,...``."""
    ok, buf = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise ValueError("JPEG encoding failed")
    return "data:image/jpeg;base64," + base64.b64encode(buf.tobytes()).decode("ascii")


def camera_strips(cameras: Iterable[Camera], video_of: Callable[[str], tuple[str | None, int]], frames: np.ndarray,
                  draw: Callable[[Camera, int, np.ndarray], np.ndarray], jpeg_quality: int, alt: str = "") -> str:
    """HTML: per camera a heading and a strip of ``frames``, each the camera's frame (blank without video) passed
    through ``draw(camera, bout_frame, image) -> image``. ``video_of(camera name)`` gives (video path or None,
    frame offset); ``alt`` prefixes each image's alt text."""
    strips = []
    for cam in cameras:
        video, offset = video_of(cam.name)
        images = read_camera_frames(video, offset, frames.tolist(), cam.image_size, cam.name)
        name = html.escape(cam.name, quote=True)
        figures = [f"<figure><img alt='{html.escape(alt, quote=True)}{name} frame {f}' src='"
                   f"{jpeg_data_uri(draw(cam, f, images[f]), jpeg_quality)}'><figcaption>{name}, frame {f}"
                   f"{'' if video else ' (no video: blank frame)'}</figcaption></figure>" for f in frames.tolist()]
        strips.append(f"<h3>{name}</h3><div class='strip'>{''.join(figures)}</div>")
    return "".join(strips)
