"""Who may take one of the ring's ids: where a detection's person stands, from one camera's box alone.

The tracker gives no more ids than the bout has people in the ring (boxers and referees). People outside the ropes
(corner crews, officials, spectators) would otherwise take a free or a lost id: with a detector that boxes them,
they took the referee's id in three of four cameras of a synthetic referee bout. The 3D ring test
(:mod:`ringcap.triangulate.ring`) comes too late for that, so each camera judges its boxes itself.

A box fixes where its person stands once his height is assumed: the rays through the box's top and bottom centres,
with a vertical segment of ``person_height_m`` between them (least squares, ``s b + h up = r t``), give his feet.
Height, not a floor, because no floor is known before the 3D stages, and people outside the ropes stand below the
canvas or are cut off by the platform: a cut box is short, so it reads farther from the camera, never nearer.
On three synthetic referee bouts (seeds 4900-4902, the truth's boxes, 12 cameras): the boxers and the referee read
at most 3.3 m from the ring's centre (99th percentile per camera), the people outside at least 4.7 m (5th
percentile per person).

A detector that draws a box past what is visible (a spectator's legs behind the platform) places him nearer: the
fourth detector fine-tune put one at 3.7 m, inside. His feet then read far below the canvas, though: the box's
bottom reaches down to the hall's floor. So :class:`RingReader` also learns the canvas's height as each camera's
boxes read it (the median feet height of the boxes reading inside the ring: the people in the ring are most of
them) and reads a box whose feet stand more than ``below_canvas_m`` under it as outside. On that fine-tune's boxes
(seed 4901): the people in the ring read 0.0-0.2 m from the canvas at the median (5th percentile 0.2-0.5 m
below), the spectators 0.8-2.6 m below it, the one at 3.7 m 0.8 m. Real calibrations put the floor anywhere; the
canvas is learnt per camera, in the gate's own readings, so no floor is assumed.

Up is the cameras' mean image up (:func:`ringcap.associate.tracking.rig_up`: capture cameras stand upright); the
centre is the roles' ring centre (:func:`ringcap.triangulate.ring.ring_centre`). Lengths m.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from ringcap.associate.tracking import rig_up
from ringcap.cameras import Camera, Rig
from ringcap.errors import ConfigError
from ringcap.triangulate.ring import RoleSettings, ring_centre

LYING_ASPECT = 1.2  # a box this much wider than tall is no standing person: no distance is read from it
CANVAS_MEMORY = 3000  # the canvas's height is the median of this many recent readings (about 30 s of a bout)


@dataclass(frozen=True)
class RingGateSettings:
    """The ``tracking.ring_gate`` config section.

    enabled: only people standing in the ring may take the ring's ids; person_height_m: the height assumed of
    everyone, m; margin_m: how far beyond the roles' ring radius a person's distance may read and still count as
    in the ring, m (the height assumption errs by ~10 % of the distance to the camera); window: a track counts as
    in the ring by the median distance of its last ``window`` detections, frames; below_canvas_m: a box whose feet
    read this far below the canvas stands off the ring's platform (a ring's is 0.9-1.2 m high), m, None: no canvas
    test; canvas_samples: boxes read inside the ring before the canvas's height is trusted.
    """

    enabled: bool = True
    person_height_m: float = 1.7
    margin_m: float = 0.5
    window: int = 15
    below_canvas_m: float | None = 0.5
    canvas_samples: int = 30

    def __post_init__(self) -> None:
        if not self.person_height_m > 0 or not self.margin_m >= 0 or self.window < 1:
            raise ConfigError("tracking.ring_gate needs person_height_m > 0, margin_m >= 0 and window >= 1, got "
                              f"{self.person_height_m}, {self.margin_m}, {self.window}")
        if (self.below_canvas_m is not None and not self.below_canvas_m > 0) or self.canvas_samples < 1:
            raise ConfigError("tracking.ring_gate needs below_canvas_m > 0 (or null) and canvas_samples >= 1, got "
                              f"{self.below_canvas_m}, {self.canvas_samples}")


@dataclass(frozen=True, eq=False)
class RingGate:
    """One camera's reading of how far a box's person stands from the ring's centre.

    camera: the camera; up (3,) unit, the world's vertical; centre (3,) m, the ring's centre; person_height_m, m;
    limit_m: a person reading farther than this stands outside the ring, m.
    """

    camera: Camera
    up: np.ndarray
    centre: np.ndarray
    person_height_m: float
    limit_m: float

    def feet(self, boxes: np.ndarray) -> np.ndarray:
        """(M, 4) x0 y0 x1 y1 px -> (M, 3) m where each box's person stands (NaN where the rays do not fix it)."""
        boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
        cx = 0.5 * (boxes[:, 0] + boxes[:, 2])
        origin, bottom = self.camera.rays(np.stack([cx, boxes[:, 3]], axis=1))
        _, top = self.camera.rays(np.stack([cx, boxes[:, 1]], axis=1))
        # s * bottom + h * up = r * top: solve for (s, r) in the least-squares sense
        a = np.stack([bottom, -top], axis=-1)  # (M, 3, 2)
        normal = np.einsum("mij,mik->mjk", a, a)
        rhs = np.einsum("mij,i->mj", a, -self.person_height_m * self.up)
        det = np.linalg.det(normal)
        ok = np.abs(det) > 1e-12
        s = np.full(len(boxes), np.nan)
        if ok.any():
            s[ok] = np.linalg.solve(normal[ok], rhs[ok][..., None])[:, 0, 0]
        s[~(s > 0)] = np.nan  # behind the camera: the rays cross only in front of it for a real person
        return np.asarray(origin + s[:, None] * bottom)

    def distances(self, boxes: np.ndarray) -> np.ndarray:
        """(M, 4) px -> (M,) m each box's person's horizontal distance from the ring's centre (NaN: not read, as
        for a box wider than tall, a person lying or bent over)."""
        return self.readings(boxes)[0]

    def readings(self, boxes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(M, 4) px -> (M,) m horizontal distances from the ring's centre, as :meth:`distances`, and (M,) m the
        height of each box's feet above the centre (along ``up``; NaN where the distance is)."""
        boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
        offset = self.feet(boxes) - self.centre
        height = offset @ self.up
        out = np.linalg.norm(offset - height[:, None] * self.up, axis=-1)
        lying = (boxes[:, 2] - boxes[:, 0]) > LYING_ASPECT * (boxes[:, 3] - boxes[:, 1])
        out[lying] = np.nan
        height[lying] = np.nan
        return np.asarray(out), np.asarray(height)


class RingReader:
    """One camera's ring test over its video: :meth:`RingGate.distances`, with the boxes whose feet read more than
    ``below_canvas_m`` under the canvas reading as outside (inf). The canvas's height is the median feet height of
    the boxes :meth:`observe` has read inside the ring (once ``canvas_samples`` are in); before that, or with
    ``below_canvas_m`` None, distances alone decide. The track stage observes a few frames ahead of the frame it
    judges, so that the first ids are judged with the canvas known."""

    def __init__(self, gate: RingGate, below_canvas_m: float | None, canvas_samples: int = 30) -> None:
        self.gate = gate
        self.below_canvas_m = below_canvas_m
        self.canvas_samples = canvas_samples
        self._heights: deque[float] = deque(maxlen=CANVAS_MEMORY)
        self.below_canvas = 0  # boxes read as outside for standing below the canvas

    @property
    def limit_m(self) -> float:
        return self.gate.limit_m

    @property
    def canvas_m(self) -> float | None:
        """The canvas's height above the ring's centre as this camera reads it, m (None: too few boxes yet)."""
        if len(self._heights) < self.canvas_samples:
            return None
        return float(np.median(np.fromiter(self._heights, np.float64)))

    def observe(self, boxes: np.ndarray) -> None:
        """Learn the canvas from one frame's (M, 4) px boxes: the feet heights of those reading inside the ring."""
        distance, height = self.gate.readings(boxes)
        self._heights.extend(height[np.isfinite(height) & (distance <= self.gate.limit_m)].tolist())

    def distances(self, boxes: np.ndarray) -> np.ndarray:
        """(M, 4) px, one frame's boxes -> (M,) m their distances from the ring's centre (inf: below the canvas;
        NaN: not read)."""
        distance, height = self.gate.readings(boxes)
        canvas = self.canvas_m
        if self.below_canvas_m is None or canvas is None:
            return distance
        below = height < canvas - self.below_canvas_m
        self.below_canvas += int(below.sum())
        return np.where(below, np.inf, distance)


def ring_reader(gate: RingGate | None, settings: RingGateSettings) -> RingReader | None:
    """A fresh :class:`RingReader` of ``gate`` for one video (None without a gate)."""
    return None if gate is None else RingReader(gate, settings.below_canvas_m, settings.canvas_samples)


def ring_gate(rig: Rig, camera: str, roles: RoleSettings, settings: RingGateSettings) -> RingGate | None:
    """The gate of ``camera`` in the bout's ``rig`` (all its cameras: they fix the centre and the vertical), or
    None when disabled. Raises ConfigError where the cameras' image ups disagree (no vertical to stand on)."""
    if not settings.enabled:
        return None
    up = rig_up(rig)
    if up is None:
        raise ConfigError("tracking.ring_gate: the cameras' image up directions disagree, so they give no vertical "
                          "(are they upright?); set tracking.ring_gate.enabled: false")
    return RingGate(rig[camera], up, ring_centre(rig, roles), settings.person_height_m,
                    roles.radius_m + settings.margin_m)
