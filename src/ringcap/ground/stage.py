"""The ground stage's door: :func:`estimate_ground` (triangulated joints, optional sheet floor -> :class:`Ground`).

The floor is taken from the bout sheet when it gives one (``floor``: ``z=<m>`` or ``nx,ny,nz,d``), else estimated
from the feet: per person and frame the sole under the lower foot, kept where that foot stands still. The sole is
the foot's lowest triangulated foot keypoint along the floor's normal (heel, big or small toe, on the foot's
outline; less ``foot_keypoint_height_m``) where the 2D source carries them
(:class:`ringcap.ground.feet3d.FootPoints`; ``sole_source`` "foot_keypoints"), else the ankle keypoint less the
person's ankle height, scaled from the body model's by leg length ("ankle_minus_body_model"). RANSAC over planes
whose normal lies near the people's mean spine direction, then least squares on the inliers (the tilt only when the
standing feet spread far enough to show it, else the normal is "up" and only the height is fitted). A floor the
feet cannot give (too few standing feet, a normal far from "up") is refused with the reason, never guessed.
The floor frame (:attr:`Ground.world_to_floor`): z along the normal, the floor at z = 0, the origin under the
people's mean pelvis position, x the world x axis projected onto the floor.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ringcap.errors import StageError
from ringcap.ground.feet import ANKLES, FootSamples, foot_samples, leg_length_m, lowest_foot_points
from ringcap.ground.feet3d import FootPoints
from ringcap.ground.plane import angle_deg, fit_plane_lsq, floor_frame, ransac_plane
from ringcap.ground.settings import GroundSettings
from ringcap.posture import pelvis, spine_up

KIND = "ground"
WORLD_Z = np.array([0.0, 0.0, 1.0])
SOLE_FROM_FEET = "foot_keypoints"  # the lowest triangulated heel / toe keypoint of the foot
SOLE_FROM_ANKLE = "ankle_minus_body_model"  # the COCO ankle less the body model's ankle height


@dataclass(frozen=True)
class PersonFeet:
    """One person's feet against the floor: ``foot_height_median_mm`` (median signed height of the sole under the
    lower foot over the plane; standing feet when there are any, else every frame), ``still_feet`` and
    ``foot_frames`` (samples), ``ankle_height_m`` used (None where the soles came from the foot keypoints),
    ``consistent`` (within ``inconsistent_foot_m``)."""

    person_id: int
    foot_height_median_mm: float | None
    still_feet: int
    foot_frames: int
    ankle_height_m: float | None
    consistent: bool


@dataclass(frozen=True, eq=False)
class Ground:
    """The floor plane ``normal . x + offset_m = 0`` of a bout in the calibration's world and its floor frame.

    normal (3,) unit, pointing up (with the people); world_to_floor (4, 4) rigid; up (3,) the people's mean spine
    direction; inlier_fraction and residual_mm (RMS distance of the inliers, mm) of the standing feet against the
    plane (None when none were usable); tilt_deg: the normal against the calibration's +Z; normal_from: what the
    tilt came from (see :func:`_fit_feet`; "sheet" for a sheet floor); feet_check: the feet's own floor when the
    sheet gave one; sole_source: what the soles of the feet came from (:data:`SOLE_FROM_FEET` or
    :data:`SOLE_FROM_ANKLE`).
    """

    bout: str
    camset: str
    source: str  # "sheet" | "feet"
    normal: np.ndarray
    offset_m: float
    world_to_floor: np.ndarray
    up: np.ndarray
    inlier_fraction: float | None
    residual_mm: float | None
    tilt_deg: float
    normal_from: str  # "feet" | "feet_line" (the feet's slope along their line, the prior across) | "prior"
    samples: int
    persons: tuple[PersonFeet, ...]
    warnings: tuple[str, ...] = ()
    feet_check: dict[str, Any] | None = field(default=None)
    sole_source: str = SOLE_FROM_ANKLE

    @property
    def inconsistent_persons(self) -> list[int]:
        return [p.person_id for p in self.persons if not p.consistent]

    def to_json(self) -> dict[str, Any]:
        """The ``results/ground/{bout}/{camset}.json`` document (metres, degrees, mm as the keys say)."""
        return {
            "kind": KIND, "bout": self.bout, "camset": self.camset, "source": self.source,
            "normal": [float(v) for v in self.normal], "offset_m": float(self.offset_m),
            "world_to_floor": [[float(v) for v in row] for row in self.world_to_floor],
            "up": [float(v) for v in self.up], "tilt_deg": float(self.tilt_deg),
            "inlier_fraction": self.inlier_fraction, "residual_mm": self.residual_mm,
            "normal_from": self.normal_from, "sole_source": self.sole_source, "samples": self.samples,
            "persons": {str(p.person_id): {"foot_height_median_mm": p.foot_height_median_mm,
                                           "still_feet": p.still_feet, "foot_frames": p.foot_frames,
                                           "ankle_height_m": p.ankle_height_m, "consistent": p.consistent}
                        for p in self.persons},
            "inconsistent_persons": self.inconsistent_persons,
            "warnings": list(self.warnings), "feet_check": self.feet_check,
        }


@dataclass(frozen=True)
class _Plane:
    normal: np.ndarray
    offset_m: float
    inliers: np.ndarray
    normal_from: str


def _tilt_prior(up: np.ndarray, max_angle_deg: float) -> np.ndarray:
    """The direction taken for a floor tilt the feet do not show: the calibration's +Z or -Z when within
    ``max_angle_deg`` of the people's up (calibrations mostly put z up, and a bending person's spine is no level),
    else the people's up."""
    for axis in (WORLD_Z, -WORLD_Z):
        if angle_deg(axis, up) <= max_angle_deg:
            return axis.copy()
    return up.copy()


def _fit_feet(samples: FootSamples, up: np.ndarray, s: GroundSettings, where: str) -> _Plane:
    """RANSAC then least squares over the standing feet; those seen by ``preferred_views`` cameras or more when
    there are enough of them (a person seen by two cameras only, with feet that may sit well off the floor, then
    cannot tilt the plane of the better-seen ones)."""
    still = samples.sole[samples.still]
    well_seen = samples.views[samples.still] >= s.preferred_views
    if well_seen.sum() >= s.min_still_feet:
        still = still[well_seen]
    if len(still) < s.min_still_feet:
        raise StageError(f"{where}: only {len(still)} standing-foot samples (need {s.min_still_feet}): the people "
                         f"never stand still enough to fit a floor; give the sheet a `floor`")
    inliers = ransac_plane(still, up, s.ransac_threshold_m, s.ransac_iterations, s.max_up_angle_deg,
                           np.random.default_rng(s.seed))
    if inliers.sum() < s.min_still_feet:
        raise StageError(f"{where}: no plane within {s.max_up_angle_deg:.0f} deg of the people's up holds "
                         f"{s.min_still_feet} of the {len(still)} standing feet (best {int(inliers.sum())}): "
                         f"incoherent floor")
    fitted = "feet"
    prior = _tilt_prior(up, s.max_up_angle_deg)
    for _ in range(3):  # least squares on the inliers, then the inliers of that plane again
        normal, d, spread, axes = fit_plane_lsq(still[inliers])
        if spread[1] < s.min_extent_m:
            # the standing feet cover a line or a patch too small to show the floor's tilt about it: the prior's
            # direction (the calibration's z, else the people's up) for what they cannot show
            along = axes[0] if spread[0] >= s.min_extent_m else np.zeros(3)
            normal = prior - (prior @ along) * along
            normal /= np.linalg.norm(normal)
            d = -float(np.median(still[inliers] @ normal))
            fitted = "feet_line" if spread[0] >= s.min_extent_m else "prior"
        if normal @ up < 0:
            normal, d = -normal, -d
        new = np.abs(still @ normal + d) < s.ransac_threshold_m
        if new.sum() < 3:
            break
        inliers = new
    if angle_deg(normal, up) > s.max_up_angle_deg:
        raise StageError(f"{where}: the standing feet's plane is {angle_deg(normal, up):.1f} deg from the people's "
                         f"up (limit {s.max_up_angle_deg:.0f}): incoherent floor normal")
    everyone = samples.sole[samples.still]  # the inliers among all standing feet, well seen or not
    return _Plane(normal, d, np.abs(everyone @ normal + d) < s.ransac_threshold_m, fitted)


def _person_feet(samples: FootSamples, normal: np.ndarray, d: float, person_ids: np.ndarray,
                 ankle_heights: np.ndarray | None, s: GroundSettings) -> tuple[PersonFeet, ...]:
    out = []
    height = samples.sole @ normal + d
    for p, pid in enumerate(person_ids):
        mine = samples.person == p
        still = mine & samples.still
        pick = still if still.any() else mine
        median = float(np.median(height[pick]) * 1000.0) if pick.any() else None
        consistent = median is None or abs(median) <= s.inconsistent_foot_m * 1000.0
        out.append(PersonFeet(int(pid), median, int(still.sum()), int(mine.sum()),
                              None if ankle_heights is None else float(ankle_heights[p]), bool(consistent)))
    return tuple(out)


def _feet_samples(points: np.ndarray, usable: np.ndarray, views: np.ndarray, fps: float, along: np.ndarray,
                  feet: FootPoints, s: GroundSettings) -> FootSamples:
    """Standing-foot samples whose soles are the feet's lowest keypoints along ``along`` (3,) unit."""
    soles = lowest_foot_points(feet.points, feet.views, points[:, :, list(ANKLES)], along, s.max_foot_from_ankle_m,
                               s.foot_keypoint_height_m)
    return foot_samples(points, usable, views, fps, along, np.zeros(points.shape[1]), s.still_speed_m_s,
                        s.max_jump_m, s.still_window_s, soles=soles)


def _sole_samples(points: np.ndarray, usable: np.ndarray, views: np.ndarray, fps: float, up: np.ndarray,
                  ankle_heights: np.ndarray, feet: FootPoints | None, s: GroundSettings, where: str
                  ) -> tuple[FootSamples, str, list[str]]:
    """The standing-foot samples -> (samples, sole source, warnings): from the foot keypoints where ``feet`` holds
    any (and ``s.foot_keypoints``) and they give ``s.min_still_feet`` standing samples, else from the ankles."""
    def from_ankles() -> FootSamples:
        return foot_samples(points, usable, views, fps, up, ankle_heights, s.still_speed_m_s, s.max_jump_m,
                            s.still_window_s)

    if feet is None or not s.foot_keypoints or not np.isfinite(feet.points).any():
        return from_ankles(), SOLE_FROM_ANKLE, []
    expected = points.shape[:2] + (6, 3)
    if feet.points.shape != expected or feet.views.shape != expected[:3]:
        raise ValueError(f"foot points {feet.points.shape} / views {feet.views.shape} do not match the joints' grid "
                         f"{expected}")
    samples = _feet_samples(points, usable, views, fps, up, feet, s)
    if samples.still.sum() >= s.min_still_feet:
        return samples, SOLE_FROM_FEET, []
    return from_ankles(), SOLE_FROM_ANKLE, [
        f"{where}: only {int(samples.still.sum())} standing feet have triangulated foot keypoints (need "
        f"{s.min_still_feet}): the soles are the ankles less the body model's ankle height"]


def _refit_along_floor(points: np.ndarray, usable: np.ndarray, views: np.ndarray, fps: float, up: np.ndarray,
                       feet: FootPoints, plane: _Plane, s: GroundSettings, where: str
                       ) -> tuple[FootSamples, _Plane] | None:
    """The foot keypoints' samples taken again with "lowest" along the fitted floor's normal instead of the people's
    mean spine (a leaning spine is no floor normal, and a foot's keypoints spread 0.2 m along the foot, so the
    spine's lean picks the toe or the heel), and the floor fitted to them; None where that refit fails."""
    samples = _feet_samples(points, usable, views, fps, plane.normal, feet, s)
    try:
        return samples, _fit_feet(samples, up, s, where)
    except StageError:
        return None


def estimate_ground(points: np.ndarray, usable: np.ndarray, views: np.ndarray, person_ids: np.ndarray, fps: float,
                    settings: GroundSettings, ankle_reference: tuple[float, float],
                    sheet_floor: tuple[np.ndarray, float] | None = None, bout: str = "", camset: str = "",
                    feet: FootPoints | None = None) -> Ground:
    """The floor of one bout x camera set.

    points (T, P, 17, 3) m COCO-17 joints in the calibration's world (NaN missing); usable (T, P, 17) bool joints
    to trust; views (T, P, 17) cameras per joint; person_ids (P,); fps Hz; ankle_reference (ankle height m, leg
    length m) of the body model (:func:`ringcap.ground.feet.body_foot_reference`; ``settings.ankle_height_m``
    replaces the height); sheet_floor (unit normal (3,), d m) from the sheet, which wins over the feet (they are
    then only checked against it); feet: the triangulated foot keypoints on the same (T, P) grid, whose lowest point
    per foot is the sole where they give enough standing feet (else, and without them, the ankle less the ankle
    height). Raises :class:`StageError` naming the bout and camera set when no floor can be found.
    """
    where = f"camera set {camset!r}"
    points = np.asarray(points, dtype=np.float64)
    up, n_up = spine_up(points)
    if up is None:
        raise StageError(f"{where}: no person-frame shows both hips and shoulders: cannot tell up from down", bout=bout)
    ref_height = settings.ankle_height_m if settings.ankle_height_m is not None else ankle_reference[0]
    legs = [leg_length_m(points, p) for p in range(points.shape[1])]
    ankle_heights = np.array([ref_height * (leg / ankle_reference[1]) if leg else ref_height for leg in legs])
    samples, sole_source, sole_warnings = _sole_samples(points, usable, views, fps, up, ankle_heights, feet,
                                                        settings, f"bout {bout!r}, {where}")
    warnings: list[str] = list(sole_warnings)
    feet_plane: _Plane | None = None
    feet_error = ""
    try:
        feet_plane = _fit_feet(samples, up, settings, where)
        if sole_source == SOLE_FROM_FEET and feet is not None:
            refit = _refit_along_floor(points, usable, views, fps, up, feet, feet_plane, settings, where)
            if refit is not None:
                samples, feet_plane = refit
    except StageError as exc:
        if sheet_floor is None:
            raise StageError(str(exc), bout=bout) from None
        feet_error = str(exc)
    hips = pelvis(points)
    centre = np.nanmean(hips[np.all(np.isfinite(hips), axis=-1)], axis=0)
    still = samples.sole[samples.still]
    feet_check: dict[str, Any] | None = None
    if sheet_floor is not None:
        normal, d = np.asarray(sheet_floor[0], dtype=np.float64), float(sheet_floor[1])
        if normal @ up < 0:
            normal, d = -normal, -d
        inliers = np.abs(still @ normal + d) < settings.ransac_threshold_m
        source, fitted = "sheet", "sheet"
        if feet_plane is None:
            feet_check = {"error": feet_error}
            warnings.append(f"bout {bout!r}, {where}: the sheet's floor is not checked against the feet: {feet_error}")
        else:
            feet_origin = centre - (feet_plane.normal @ centre + feet_plane.offset_m) * feet_plane.normal
            gap_m = float(feet_origin @ normal + d)  # the feet's floor under the people, above the sheet's
            tilt = angle_deg(feet_plane.normal, normal)
            feet_check = {"normal": [float(v) for v in feet_plane.normal], "offset_m": feet_plane.offset_m,
                          "height_over_sheet_floor_m": gap_m, "angle_to_sheet_floor_deg": tilt}
            if abs(gap_m) > settings.sheet_disagreement_m:
                warnings.append(f"bout {bout!r}, {where}: the sheet's floor and the feet's disagree: the people stand "
                                f"on a floor {gap_m * 1000:.0f} mm above the sheet's (limit "
                                f"{settings.sheet_disagreement_m * 1000:.0f} mm), {tilt:.1f} deg apart")
    else:
        assert feet_plane is not None
        normal, d, inliers = feet_plane.normal, feet_plane.offset_m, feet_plane.inliers
        source, fitted = "feet", feet_plane.normal_from
    residual = float(np.sqrt(np.mean((still[inliers] @ normal + d) ** 2)) * 1000.0) if inliers.any() else None
    tilt_deg = angle_deg(normal, WORLD_Z)
    if tilt_deg > 90.0:
        warnings.append(f"bout {bout!r}, {where}: the calibration's z axis points down (the floor's up is "
                        f"{tilt_deg:.1f} deg from +Z); the floor frame turns it up")
    persons = _person_feet(samples, normal, d, np.asarray(person_ids),
                           ankle_heights if sole_source == SOLE_FROM_ANKLE else None, settings)
    for p in persons:
        if not p.consistent:
            warnings.append(f"bout {bout!r}, {where}: person {p.person_id}'s feet sit a median "
                            f"{p.foot_height_median_mm:.0f} mm from the floor (limit "
                            f"{settings.inconsistent_foot_m * 1000:.0f} mm): inconsistent with it")
    return Ground(bout, camset, source, normal, d, floor_frame(normal, d, centre), up,
                  float(inliers.mean()) if len(still) else None, residual, tilt_deg, fitted, int(len(still)),
                  persons, tuple(warnings), feet_check, sole_source)
