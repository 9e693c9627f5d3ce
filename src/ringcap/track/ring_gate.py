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
percentile per person). A detector that draws a box past what is visible (a spectator's legs behind the platform)
or a spectator standing at the apron reads nearer: which floor a box stands on is not tested here.

Up is the cameras' mean image up (:func:`ringcap.associate.tracking.rig_up`: capture cameras stand upright); the
centre is the roles' ring centre (:func:`ringcap.triangulate.ring.ring_centre`). Lengths m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ringcap.associate.tracking import rig_up
from ringcap.cameras import Camera, Rig
from ringcap.errors import ConfigError
from ringcap.triangulate.ring import RoleSettings, ring_centre

LYING_ASPECT = 1.2  # a box this much wider than tall is no standing person: no distance is read from it


@dataclass(frozen=True)
class RingGateSettings:
    """The ``tracking.ring_gate`` config section.

    enabled: only people standing in the ring may take the ring's ids; person_height_m: the height assumed of
    everyone, m; margin_m: how far beyond the roles' ring radius a person's distance may read and still count as
    in the ring, m (the height assumption errs by ~10 % of the distance to the camera); window: a track counts as
    in the ring by the median distance of its last ``window`` detections, frames.
    """

    enabled: bool = True
    person_height_m: float = 1.7
    margin_m: float = 0.5
    window: int = 15

    def __post_init__(self) -> None:
        if not self.person_height_m > 0 or not self.margin_m >= 0 or self.window < 1:
            raise ConfigError("tracking.ring_gate needs person_height_m > 0, margin_m >= 0 and window >= 1, got "
                              f"{self.person_height_m}, {self.margin_m}, {self.window}")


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
        boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
        offset = self.feet(boxes) - self.centre
        out = np.linalg.norm(offset - (offset @ self.up)[:, None] * self.up, axis=-1)
        lying = (boxes[:, 2] - boxes[:, 0]) > LYING_ASPECT * (boxes[:, 3] - boxes[:, 1])
        out[lying] = np.nan
        return np.asarray(out)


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
