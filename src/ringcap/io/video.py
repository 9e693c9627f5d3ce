"""Video files: probing end to end and reading frames (OpenCV's FFmpeg backend)."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import cv2
import numpy as np

from ringcap.errors import VideoError


@dataclass(frozen=True)
class VideoInfo:
    """What decoding a whole video found. ``frames`` counts decoded frames; ``declared_frames`` the container's."""

    path: str
    frames: int
    declared_frames: int
    fps: float  # Hz, as the container declares it
    width: int  # px
    height: int  # px
    codec: str


def _open(path: str | os.PathLike[str], camera: str | None) -> cv2.VideoCapture:
    who = f"camera {camera!r} video {str(path)!r}" if camera else f"video {str(path)!r}"
    if not Path(path).is_file():
        raise VideoError(f"{who}: file does not exist")
    cap = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG)
    if not cap.isOpened():
        raise VideoError(f"{who}: cannot be opened (not a video, or a codec OpenCV lacks)")
    return cap


def video_size(path: str | os.PathLike[str], camera: str | None = None) -> tuple[int, int]:
    """(width, height) px that the container of ``path`` declares, without decoding (see :func:`probe_video`)."""
    cap = _open(path, camera)
    try:
        return int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
    finally:
        cap.release()


def probe_video(path: str | os.PathLike[str], camera: str | None = None) -> VideoInfo:
    """Decode every frame of ``path`` and report what was found.

    Raises :class:`VideoError` naming the camera and file when it cannot be opened, holds no frame, stops decoding
    before the frame count its container declares (truncated or corrupt), or changes size mid-stream.
    """
    who = f"camera {camera!r} video {str(path)!r}" if camera else f"video {str(path)!r}"
    cap = _open(path, camera)
    try:
        declared = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
        fps = float(cap.get(cv2.CAP_PROP_FPS))
        fourcc = int(cap.get(cv2.CAP_PROP_FOURCC))
        codec = "".join(chr((fourcc >> (8 * i)) & 0xFF) for i in range(4)).strip("\x00")
        width = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH))
        height = int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
        frames = 0
        while True:
            ok, image = cap.read()
            if not ok:
                break
            if image.shape[1] != width or image.shape[0] != height:
                raise VideoError(f"{who}: frame {frames} is {image.shape[1]}x{image.shape[0]} px, "
                                 f"the stream declares {width}x{height}")
            frames += 1
    finally:
        cap.release()
    if frames == 0:
        raise VideoError(f"{who}: no frame could be decoded (empty or corrupt file)")
    if declared < 0 or not fps > 0:
        raise VideoError(f"{who}: the container is damaged (it declares {declared} frames at {fps:g} fps)")
    if declared > 0 and frames < declared:
        raise VideoError(f"{who}: truncated or corrupt: decoding stopped after {frames} of the {declared} frames "
                         f"the container declares")
    return VideoInfo(str(path), frames, declared, fps, width, height, codec)


def iter_frames(path: str | os.PathLike[str], camera: str | None = None,
                frames: set[int] | None = None) -> Iterator[tuple[int, np.ndarray]]:
    """Yield ``(index, BGR image (H, W, 3) uint8)`` for every frame, or only for the indices in ``frames``."""
    cap = _open(path, camera)
    try:
        index = 0
        last = max(frames) if frames else None
        while last is None or index <= last:
            if frames is not None and index not in frames:
                if not cap.grab():
                    return
            else:
                ok, image = cap.read()
                if not ok:
                    return
                yield index, image
            index += 1
    finally:
        cap.release()
