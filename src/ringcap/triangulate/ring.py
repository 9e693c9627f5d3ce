"""The ring's extent: people outside the ropes (role ``other``, standing beyond the ring) are not reconstructed.

A person is outside when the median over frames of his pelvis's horizontal distance from the ring's centre exceeds
the ring's radius.

The ring is taken as the horizontal disc of radius ``ring_half_width_m + ring_margin_m`` about its centre: a
calibration's world says nothing of how the ring's square is turned, so the disc keeps the whole of each side and
cuts the corners (the boxers and the referee are never dropped, wherever they stand). The centre is the config's
``roles.ring_centre_m`` (calibration world, m) or, by default, the point nearest all cameras' optical axes (least
squares: the cameras of a bout look at the ring). "Horizontal" is across the people's own up (their mean spine
direction, :func:`ringcap.posture.spine_up`), so the centre's height does not matter and no world frame is assumed.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ringcap.cameras import Rig
from ringcap.errors import ConfigError
from ringcap.io.ground_truth import ROLE_OTHER
from ringcap.posture import pelvis as pelvis_of
from ringcap.posture import spine_up
from ringcap.triangulate.stage import Joints3D

AXIS_PRIOR_WEIGHT = 1e-3  # pull toward the mean camera centre where the axes leave a direction free (parallel axes)


@dataclass(frozen=True)
class RoleSettings:
    """The ``roles`` config section: the ring's extent and whether people outside it are kept.

    ring_half_width_m: half the ring's width inside the ropes, m; ring_margin_m: how far beyond it a person may
    stand and still count as in the ring, m; ring_centre_m: (x, y, z) m in the calibration's world, None: from the
    cameras' optical axes; keep_outside: keep persons of role ``other`` standing outside in the 3D tables.
    """

    ring_half_width_m: float = 3.0
    ring_margin_m: float = 0.5
    ring_centre_m: tuple[float, float, float] | None = None
    keep_outside: bool = False

    def __post_init__(self) -> None:
        if not self.ring_half_width_m > 0 or not self.ring_margin_m >= 0:
            raise ConfigError("roles.ring_half_width_m must be > 0 and roles.ring_margin_m >= 0, got "
                              f"{self.ring_half_width_m}, {self.ring_margin_m}")
        if self.ring_centre_m is not None and (len(self.ring_centre_m) != 3
                                               or not np.all(np.isfinite(self.ring_centre_m))):
            raise ConfigError(f"roles.ring_centre_m must be three finite numbers (m) or null, got "
                              f"{self.ring_centre_m}")

    @property
    def radius_m(self) -> float:
        """How far from the ring's centre (horizontally, m) a person still counts as in the ring."""
        return self.ring_half_width_m + self.ring_margin_m


def axes_meeting_point(rig: Rig) -> np.ndarray:
    """(3,) m: the point nearest all cameras' optical axes in the least-squares sense (sum of squared distances to
    the lines), lightly pulled toward the mean camera centre so that parallel axes still give one point."""
    centres = np.stack([cam.center for cam in rig])
    axes = np.stack([cam.R[2] for cam in rig])  # each camera's viewing direction in the world (unit)
    across = np.eye(3)[None] - axes[:, :, None] * axes[:, None, :]  # (C, 3, 3) projection off each axis
    weight = AXIS_PRIOR_WEIGHT * len(centres)
    lhs = across.sum(axis=0) + weight * np.eye(3)
    rhs = np.einsum("cij,cj->i", across, centres) + weight * centres.mean(axis=0)
    return np.asarray(np.linalg.solve(lhs, rhs))


def ring_centre(rig: Rig, settings: RoleSettings) -> np.ndarray:
    """(3,) m the ring's centre in the calibration's world: the config's, else :func:`axes_meeting_point`."""
    if settings.ring_centre_m is not None:
        return np.asarray(settings.ring_centre_m, dtype=np.float64)
    return axes_meeting_point(rig)


def ring_distances(points: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """points (T, P, 17, 3) m -> (P,) m each person's median over frames of his pelvis's (where a hip is missing:
    his joints' mean) horizontal distance from ``centre`` (across the people's up; NaN for a person never seen).
    The median of distances, not the distance of a per-axis median position, which depends on the world's axes."""
    points = np.asarray(points, dtype=np.float64)
    pelvis = pelvis_of(points)
    # where the hips are missing (a person half hidden at the edge of the views), the mean of his joints seen
    seen = np.isfinite(points).all(axis=-1)
    with np.errstate(invalid="ignore"):
        body = np.where(seen[..., None], points, 0.0).sum(axis=2) / seen.sum(axis=2)[..., None]
    pelvis = np.where(np.isfinite(pelvis).all(axis=-1, keepdims=True), pelvis, body)
    up, _ = spine_up(points)
    if up is None:  # nobody's hips and shoulders seen together: the calibration's z
        up = np.array([0.0, 0.0, 1.0])
    out = np.full(pelvis.shape[1], np.nan)
    for p in range(pelvis.shape[1]):
        offset = pelvis[np.isfinite(pelvis[:, p]).all(axis=-1), p] - centre
        if len(offset):
            out[p] = float(np.median(np.linalg.norm(offset - (offset @ up)[:, None] * up, axis=-1)))
    return out


def outside_ring(joints: Joints3D, centre: np.ndarray, settings: RoleSettings) -> np.ndarray:
    """(P,) bool: the person stands outside the ring (:func:`ring_distances` beyond ``settings.radius_m``)."""
    distance = ring_distances(joints.points, centre)
    return np.isfinite(distance) & (distance > settings.radius_m)


def drop_outside(joints: Joints3D, centre: np.ndarray, settings: RoleSettings
                 ) -> tuple[Joints3D, dict[int, dict[str, object]]]:
    """Remove the persons of role ``other`` who stand outside the ring (:func:`ring_distances`; unless
    ``settings.keep_outside``) -> (joints of the others, {person id: {ring_distance_m, dropped (reason or None)}}
    for every person). Boxers and referees are never removed; joints without roles are returned whole."""
    distance = ring_distances(joints.points, centre)
    roles = joints.role or ()
    outside = np.array([bool(roles) and roles[p] == ROLE_OTHER and distance[p] > settings.radius_m
                        for p in range(len(joints.person_id))], bool)
    drop = outside & (not settings.keep_outside)
    report: dict[int, dict[str, object]] = {}
    for p, pid in enumerate(joints.person_id.tolist()):
        report[int(pid)] = {
            "ring_distance_m": float(distance[p]) if np.isfinite(distance[p]) else None,
            "dropped": (f"outside the ring ({distance[p]:.2f} m from its centre > {settings.radius_m:g} m)"
                        if drop[p] else None)}
    if not drop.any():
        return joints, report
    keep = np.flatnonzero(~drop)
    kept = replace(joints, person_id=joints.person_id[keep], points=joints.points[:, keep],
                   reproj_error_px=joints.reproj_error_px[:, keep], views_used=joints.views_used[:, keep],
                   source=joints.source[:, keep], role=tuple(roles[p] for p in keep))
    return kept, report
