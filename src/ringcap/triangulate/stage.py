"""The triangulation stage's door: associated 2D keypoints -> smooth 3D COCO17 joints per person and frame.

Pipeline (each step in its own module): undistort (``Rig.undistort_points``) -> Eq. 1 weighted DLT with view
rejection (:mod:`.dlt`) -> outlier flags, spline gap filling and zero-phase smoothing (:mod:`.outliers`) -> EKF/RTS
for the stretches still missing, using even single views (:mod:`.ekf`).

Arrow schema of :meth:`Joints3D.to_table` (``kind = "joints3d"``), one row per frame and person with any joint:

===============  =============================  ===============================================================
column           Arrow type                     meaning
===============  =============================  ===============================================================
frame            int32                          frame index in the bout's synchronized timeline
person_id        int32                          global person id (from the association)
x_m, y_m, z_m    fixed_size_list<float32>[17]   COCO17 joint position, world frame, metres, Z up; NaN = missing
reproj_error_px  fixed_size_list<float32>[17]   mean reprojection error over the views used (or seen), px
n_views          fixed_size_list<int8>[17]      views used by the triangulation (0 for spline / EKF)
views_mask       fixed_size_list<int32>[17]     bit c set = camera c (metadata ``cameras`` order) used
source           fixed_size_list<int8>[17]      0 missing, 1 triangulated, 2 spline-filled, 3 EKF
role             string                         'boxer', 'referee' or 'other' (:mod:`.roles`); optional
===============  =============================  ===============================================================
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np
import pyarrow as pa

from ringcap.associate.result import Association
from ringcap.cameras import Rig
from ringcap.errors import ConfigError, StageError
from ringcap.io.keypoints2d import Keypoints2D
from ringcap.joints import COCO17
from ringcap.triangulate.dlt import reprojection_errors, triangulate_robust, view_weights
from ringcap.triangulate.ekf import EKFSettings, ekf_track
from ringcap.triangulate.outliers import TrajectorySettings, clean_trajectories

N_JOINTS = len(COCO17)
KIND = "joints3d"


class Source(IntEnum):
    """Where a joint's position came from."""

    MISSING = 0
    TRIANGULATED = 1
    SPLINE = 2
    EKF = 3


@dataclass(frozen=True)
class TriangulationSettings:
    """Knobs of :func:`triangulate_bout`.

    weighting: ``"person_mean"`` (Eq. 1: μ_j = mean confidence of the person's keypoints in camera j) or
        ``"joint"`` (each keypoint's own confidence).
    min_confidence: keypoints below this detector confidence are not used as views.
    reject_threshold_px: a view whose reprojection error exceeds this is dropped (while ≥ 2 remain), px.
    use_ekf: fill stretches that the splines leave missing with the EKF/RTS smoother.
    ekf_context_frames: frames of context on either side of a missing stretch given to the EKF.
    """

    weighting: str = "person_mean"
    min_confidence: float = 0.1
    reject_threshold_px: float = 15.0
    use_ekf: bool = True
    ekf_context_frames: int = 30
    trajectory: TrajectorySettings = field(default_factory=TrajectorySettings)
    ekf: EKFSettings = field(default_factory=EKFSettings)

    def __post_init__(self) -> None:
        if self.weighting not in ("person_mean", "joint"):
            raise ConfigError(f"triangulate.weighting must be 'person_mean' or 'joint', got {self.weighting!r}")
        if not 0.0 <= self.min_confidence <= 1.0 or not self.reject_threshold_px > 0:
            raise ConfigError("triangulate.min_confidence must lie in [0, 1] and reject_threshold_px be > 0")
        if self.ekf_context_frames < 1:
            raise ConfigError(f"triangulate.ekf_context_frames must be >= 1, got {self.ekf_context_frames}")


@dataclass(frozen=True, eq=False)
class Joints3D:
    """3D COCO17 joints of one bout and camera set, on a dense frame grid.

    frame (T,) int64; person_id (P,) int64; points (T, P, 17, 3) m; reproj_error_px (T, P, 17);
    views_used (T, P, 17, C) bool (rig order, ``cameras``); source (T, P, 17) int8 (:class:`Source`);
    role (P,) each person's role (:mod:`ringcap.triangulate.roles`), None where not assigned (all boxers).
    """

    frame: np.ndarray
    person_id: np.ndarray
    cameras: tuple[str, ...]
    points: np.ndarray
    reproj_error_px: np.ndarray
    views_used: np.ndarray
    source: np.ndarray
    role: tuple[str, ...] | None = None

    @property
    def n_views(self) -> np.ndarray:
        """(T, P, 17) views used by the triangulation."""
        return self.views_used.sum(axis=-1)

    def to_table(self) -> pa.Table:
        """Rows (frame, person) with at least one joint present; schema in the module docstring."""
        present = (self.source != Source.MISSING).any(axis=-1)  # (T, P)
        ti, pi = np.nonzero(present)
        bits = (self.views_used.astype(np.int64) << np.arange(len(self.cameras))).sum(axis=-1)

        def fixed(values: np.ndarray, kind: pa.DataType) -> pa.FixedSizeListArray:
            return pa.FixedSizeListArray.from_arrays(pa.array(values.reshape(-1), kind), N_JOINTS)

        pts = self.points[ti, pi]
        return pa.table({
            "frame": pa.array(self.frame[ti].astype(np.int32)),
            "person_id": pa.array(self.person_id[pi].astype(np.int32)),
            "x_m": fixed(pts[..., 0].astype(np.float32), pa.float32()),
            "y_m": fixed(pts[..., 1].astype(np.float32), pa.float32()),
            "z_m": fixed(pts[..., 2].astype(np.float32), pa.float32()),
            "reproj_error_px": fixed(self.reproj_error_px[ti, pi].astype(np.float32), pa.float32()),
            "n_views": fixed(self.n_views[ti, pi].astype(np.int8), pa.int8()),
            "views_mask": fixed(bits[ti, pi].astype(np.int32), pa.int32()),
            "source": fixed(self.source[ti, pi].astype(np.int8), pa.int8()),
            **({} if self.role is None else {"role": pa.array([self.role[p] for p in pi], pa.string())}),
        })

    def table_metadata(self) -> dict[str, object]:
        """Metadata for :func:`ringcap.io.parquet.write_table` next to :meth:`to_table`."""
        return {"joint_names": list(COCO17), "cameras": list(self.cameras),
                "units": {"x_m": "m", "y_m": "m", "z_m": "m", "reproj_error_px": "px"},
                "source_codes": {s.name.lower(): int(s) for s in Source}}


def _gather(keypoints: Keypoints2D, association: Association, rig: Rig,
            bout: str | None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """-> frames (T,), persons (P,), xy (T, P, C, 17, 2) distorted px (NaN absent), conf (T, P, C, 17)."""
    if len(association) == 0:
        raise StageError("the association is empty: no person to triangulate", bout=bout)
    index = {name: i for i, name in enumerate(rig.names)}
    unknown = sorted(set(np.unique(association.camera)) - set(index))
    if unknown:
        raise StageError(f"association names cameras not in the rig: {unknown}", bout=bout)
    if association.row.max() >= len(keypoints) or association.row.min() < 0:
        raise StageError(f"association rows point outside the keypoints table ({len(keypoints)} rows)", bout=bout)
    if np.any(keypoints.frame[association.row] != association.frame):
        raise StageError("association rows disagree with the keypoints table on frame numbers", bout=bout)
    f0, f1 = int(association.frame.min()), int(association.frame.max())
    frames = np.arange(f0, f1 + 1)
    persons = np.unique(association.person_id)
    ti = association.frame - f0
    pi = np.searchsorted(persons, association.person_id)
    ci = np.array([index[c] for c in association.camera])
    xy = np.full((len(frames), len(persons), len(rig), N_JOINTS, 2), np.nan)
    conf = np.zeros((len(frames), len(persons), len(rig), N_JOINTS))
    xy[ti, pi, ci] = keypoints.xy[association.row]
    conf[ti, pi, ci] = np.nan_to_num(keypoints.confidence[association.row])
    return frames, persons, xy, conf


def _ekf_windows(need: np.ndarray, context: int) -> list[tuple[int, int]]:
    """(T,) bool frames needing the EKF -> [(start, stop)) windows with ``context`` frames either side, merged."""
    t = len(need)
    grown = np.zeros(t + 1, dtype=np.int64)
    idx = np.flatnonzero(need)
    np.add.at(grown, np.maximum(idx - context, 0), 1)
    np.add.at(grown, np.minimum(idx + context + 1, t), -1)
    active = np.cumsum(grown[:-1]) > 0
    edges = np.flatnonzero(np.diff(np.concatenate([[0], active.astype(np.int8), [0]])))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist()))


def triangulate_bout(keypoints: Keypoints2D, association: Association, rig: Rig,
                     settings: TriangulationSettings, *, fps_hz: float, bout: str | None = None) -> Joints3D:
    """Associated 2D detections of one bout -> :class:`Joints3D` (see the module docstring for the steps)."""
    if not fps_hz > 0:
        raise StageError(f"fps must be > 0, got {fps_hz}", bout=bout)
    frames, persons, xy_raw, conf = _gather(keypoints, association, rig, bout)
    n_t, n_p, n_c = xy_raw.shape[:3]
    und = rig.undistort_points(np.moveaxis(xy_raw, 2, 0))  # (C, T, P, 17, 2)
    xy = np.moveaxis(und, 0, 3)  # (T, P, 17, C, 2)
    conf_j = np.moveaxis(conf, 2, 3)  # (T, P, 17, C)
    usable = (conf_j >= settings.min_confidence) & np.isfinite(xy).all(axis=-1)
    weight = view_weights(conf_j, per_joint=settings.weighting == "joint", joint_axis=-2)
    weight = np.where(usable, weight, 0.0)
    P = rig.projection_matrices()

    robust = triangulate_robust(P, xy, weight, threshold_px=settings.reject_threshold_px)
    cleaned = clean_trajectories(robust.points, robust.reproj_error_px, fps_hz, settings.trajectory)
    points = cleaned.points
    source = np.full((n_t, n_p, N_JOINTS), Source.MISSING, dtype=np.int8)
    finite = np.isfinite(points).all(axis=-1)
    source[finite] = Source.TRIANGULATED
    source[finite & cleaned.filled] = Source.SPLINE
    views_used = robust.views_used & (source == Source.TRIANGULATED)[..., None]

    if settings.use_ekf:
        points, source = _fill_by_ekf(P, xy, np.where(usable, conf_j, 0.0), points, source, fps_hz, settings)

    # Report reprojection error of the final points over the views used, or every usable view where none were.
    views = np.where(views_used.any(axis=-1, keepdims=True), views_used, usable)
    err = reprojection_errors(P, points, xy)
    with np.errstate(invalid="ignore"):
        reproj = np.where(views, err, 0.0).sum(axis=-1) / views.sum(axis=-1)
    reproj[source == Source.MISSING] = np.nan
    return Joints3D(frames, persons, rig.names, points, reproj, views_used, source)


def _fill_by_ekf(P: np.ndarray, xy: np.ndarray, conf: np.ndarray, points: np.ndarray, source: np.ndarray,
                 fps_hz: float, settings: TriangulationSettings) -> tuple[np.ndarray, np.ndarray]:
    """Run the EKF over windows around missing stretches of trajectories that have 3D evidence somewhere."""
    n_t = points.shape[0]
    flat_pts = points.reshape(n_t, -1, 3)
    flat_src = source.reshape(n_t, -1).copy()
    flat_xy = xy.reshape((n_t, -1) + xy.shape[-2:])
    flat_conf = conf.reshape(n_t, -1, conf.shape[-1])
    known = np.isfinite(flat_pts).all(axis=-1)
    missing = ~known & known.any(axis=0)
    out = flat_pts.copy()
    for start, stop in _ekf_windows(missing.any(axis=1), settings.ekf_context_frames):
        cols = np.flatnonzero(missing[start:stop].any(axis=0) & known[start:stop].any(axis=0))
        if cols.size == 0:
            continue
        result = ekf_track(P, flat_xy[start:stop, cols], flat_conf[start:stop, cols], flat_pts[start:stop, cols],
                           fps_hz, settings.ekf)
        take = missing[start:stop, cols] & result.confident
        window = out[start:stop, cols]
        window[take] = result.points[take]
        out[start:stop, cols] = window
        src = flat_src[start:stop, cols]
        src[take] = Source.EKF
        flat_src[start:stop, cols] = src
    return out.reshape(points.shape), flat_src.reshape(source.shape)
