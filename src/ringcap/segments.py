"""Long bouts in time segments: the plan (which frames each segment owns and fits), its JSON form, and the
cross-fade weights every join shares.

A bout of ``n`` frames at ``fps`` Hz is cut into segments of ``length_s`` seconds (L frames). Segment i *owns* its
core ``[start, stop)`` (the cores tile the bout) and is computed over its context ``[start - O, stop + O)`` clipped
to the bout (O = ``overlap_s`` in frames), so consecutive segments share the 2 O frames around their seam; a join
cross-fades them there (:func:`crossfade_weights`, the ramp the fit also uses between its internal windows). A
remainder shorter than half a segment (or than the 2 O a seam needs) is merged into the last segment, so a bout
shorter than 1.5 segments is one segment and every core is at least 2 O frames long: no frame is in more than two
contexts.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from ringcap.errors import ConfigError, StageError


@dataclass(frozen=True)
class SegmentSettings:
    """Config ``segments``. length_s: a segment's core, s (> 0); overlap_s: the context added on each side of a
    seam and cross-faded, s (>= 0, less than half of length_s)."""

    length_s: float = 20.0
    overlap_s: float = 2.0

    def __post_init__(self) -> None:
        if not self.length_s > 0 or not 0 <= self.overlap_s < self.length_s / 2:
            raise ConfigError(f"segments: need length_s > 0 and 0 <= overlap_s < length_s / 2, got length_s "
                              f"{self.length_s}, overlap_s {self.overlap_s}")


@dataclass(frozen=True)
class Segment:
    """One segment in bout frame numbers: it owns ``[start, stop)`` and is computed over ``[context_start,
    context_stop)`` (its core plus the overlap on each side that has a neighbour)."""

    index: int
    start: int
    stop: int
    context_start: int
    context_stop: int

    @property
    def n_context(self) -> int:
        return self.context_stop - self.context_start


@dataclass(frozen=True)
class SegmentPlan:
    """The segments of one bout x camera set: frames ``first_frame .. first_frame + n_frames - 1`` at ``fps`` Hz."""

    first_frame: int
    n_frames: int
    fps: float
    overlap_frames: int
    segments: tuple[Segment, ...]

    def __len__(self) -> int:
        return len(self.segments)

    def to_json(self) -> dict[str, Any]:
        return {"first_frame": self.first_frame, "n_frames": self.n_frames, "fps": self.fps,
                "overlap_frames": self.overlap_frames, "segments": [asdict(s) for s in self.segments]}

    @classmethod
    def from_json(cls, data: Mapping[str, Any], where: str = "segment plan") -> "SegmentPlan":
        try:
            segments = tuple(Segment(**s) for s in data["segments"])
            return cls(int(data["first_frame"]), int(data["n_frames"]), float(data["fps"]),
                       int(data["overlap_frames"]), segments)
        except (KeyError, TypeError) as exc:
            raise StageError(f"{where}: not a segment plan ({exc})") from exc


def plan_segments(first_frame: int, n_frames: int, fps: float, settings: SegmentSettings) -> SegmentPlan:
    """Cut frames ``first_frame .. first_frame + n_frames - 1`` into segments (module docstring)."""
    if n_frames < 1 or not fps > 0:
        raise StageError(f"cannot plan segments of {n_frames} frames at {fps} fps")
    length = max(1, round(settings.length_s * fps))
    overlap = min(round(settings.overlap_s * fps), (length - 1) // 2)
    count = n_frames // length
    if n_frames - count * length >= max(length / 2, 2 * overlap):  # a long enough remainder is its own segment
        count += 1
    count = max(count, 1)
    bounds = [i * length for i in range(count)] + [n_frames]
    segments = tuple(Segment(i, first_frame + a, first_frame + b, first_frame + max(a - overlap, 0),
                             first_frame + min(b + overlap, n_frames))
                     for i, (a, b) in enumerate(zip(bounds[:-1], bounds[1:])))
    return SegmentPlan(first_frame, n_frames, fps, overlap, segments)


def crossfade_weights(n: int, overlap: int) -> np.ndarray:
    """(n,) weight of the newer of two overlapping pieces over its ``n`` frames, the first ``overlap`` shared with
    the older: (1 .. overlap) / (overlap + 1) there (never 0 or 1: both pieces count at every shared frame), then 1.
    The older piece weighs 1 - this."""
    ramp = np.ones(n)
    if overlap > 0:
        ramp[:overlap] = np.arange(1, overlap + 1) / (overlap + 1)
    return ramp


def shared_frames(previous: Segment | None, segment: Segment) -> int:
    """Frames at the start of ``segment``'s context that ``previous``'s context also covers (0 for the first)."""
    return 0 if previous is None else max(previous.context_stop - segment.context_start, 0)
