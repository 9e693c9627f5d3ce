"""The association stage's door: 2D detections of all views and frames -> global person ids per detection."""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

from ringcap.associate.result import Association
from ringcap.associate.settings import AssociationSettings
from ringcap.associate.tracking import Track, Tracker, rig_up
from ringcap.associate.views import FrameDetections, bout_pair_costs, build_groups
from ringcap.cameras import Rig
from ringcap.errors import StageError
from ringcap.io.keypoints2d import Keypoints2D

# (frame, track, camera index, row, n_views, epipolar px, reprojection px)
Record = tuple[int, Track, int, int, int, float, float]


def _prepare(kp: Keypoints2D, rig: Rig, s: AssociationSettings) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                                           np.ndarray, np.ndarray]:
    """Per row: (N,) camera index, (N, 17, 2) undistorted px, (N, 17) weights, (N, 2) undistorted box centre,
    (N,) usable."""
    unknown = sorted(set(kp.cameras) - set(rig.names))
    if unknown:
        raise StageError(f"keypoints name cameras {unknown} that the rig lacks (rig has {', '.join(rig.names)})")
    n = len(kp)
    cam = np.zeros(n, np.int64)
    xy = np.full((n, 17, 2), np.nan)
    centre = np.full((n, 2), np.nan)
    box = kp.box.astype(np.float64)
    for c, camera in enumerate(rig.cameras):
        rows = np.flatnonzero(kp.camera == camera.name)
        cam[rows] = c
        if len(rows):
            xy[rows] = camera.undistort_points(kp.xy[rows].astype(np.float64))
            centre[rows] = camera.undistort_points(0.5 * (box[rows, :2] + box[rows, 2:]))
    conf = kp.confidence.astype(np.float64)
    weight = np.where(np.isfinite(xy).all(axis=-1) & (conf >= s.min_joint_confidence), conf, 0.0)
    usable = (weight > 0).sum(axis=1) >= s.min_keypoints
    return cam, xy, weight, centre, usable


def _identity_prior(labels: np.ndarray, gate_px: float) -> np.ndarray:
    """(D,) linked track per detection (-1 none) -> (D, D) px added to pair costs for matching: pairs whose
    per-view ids are linked to the same track are preferred, pairs linked to different tracks come last among
    the geometrically valid ones."""
    known = labels >= 0
    both = known[:, None] & known[None]
    same = labels[:, None] == labels[None]
    return np.where(both & same, -0.5 * gate_px, np.where(both, gate_px, 0.0))


def _attach_single_views(frame: int, singles: np.ndarray, det: FrameDetections, labels: np.ndarray,
                         P_all: np.ndarray, tracker: Tracker, taken: dict[int, set[int]], s: AssociationSettings
                         ) -> list[tuple[int, Track]]:
    """Give 1-view detections (indices into ``det``) to tracks: by their per-view track id's link, else by the
    distance to the track's predicted joints reprojected into that camera (Hungarian per camera, gated)."""
    out: list[tuple[int, Track]] = []
    for c in np.unique(det.cam[singles]):
        mine = singles[det.cam[singles] == c]
        tracks = tracker.candidates_for_view(frame, taken.setdefault(int(c), set()))
        if not tracks:
            continue
        joints = np.stack([t.predict(frame)[1] for t in tracks])  # (K, 17, 3)
        h = joints @ P_all[c, :, :3].T + P_all[c, :, 3]
        with np.errstate(invalid="ignore", divide="ignore"):
            proj = np.where(h[..., 2:] > 0, h[..., :2] / h[..., 2:], np.nan)  # (K, 17, 2)
        dist = np.linalg.norm(det.xy[mine][:, None] - proj[None], axis=-1)  # (m, K, 17)
        w = np.where(np.isfinite(dist), det.weight[mine][:, None], 0.0)
        wsum = w.sum(axis=-1)
        with np.errstate(invalid="ignore", divide="ignore"):
            cost = np.where((w > 0).sum(axis=-1) >= s.min_common_joints,
                            (np.nan_to_num(dist) * w).sum(axis=-1) / wsum, np.inf)
        vote = labels[mine][:, None] == np.array([t.key for t in tracks])[None]
        cost = np.where(vote & np.isfinite(cost), 0.0, cost)  # the per-view tracker already says who this is
        ok = cost <= s.max_single_view_px
        r, k = linear_sum_assignment(np.where(ok, cost, 1e9))
        for i, j in zip(r, k):
            if ok[i, j]:
                out.append((int(mine[i]), tracks[j]))
                taken[int(c)].add(tracks[j].key)
    return out


def associate(keypoints: Keypoints2D, rig: Rig, settings: AssociationSettings) -> Association:
    """Link 2D detections across views and frames to global person ids.

    ``keypoints``: all detections of one bout (cameras named as in ``rig``, distorted px). Pair costs of all
    same-frame detections are computed for the bout at once (:func:`~ringcap.associate.views.bout_pair_costs`).
    Per frame: Hungarian matches per camera pair, with per-view track ids linked to tracks in earlier frames as a
    prior among the geometrically valid matches, cycle-consistent grouping, rough weighted DLT with reprojection
    gate (:mod:`ringcap.associate.views`); then ground-plane tracking with re-linking after occlusion and identity
    memory of the per-view ids, 1-view detections attached as 2D-only evidence; over the bout, rejection of short,
    implausible or surplus tracks and merging of fragments (:mod:`ringcap.associate.tracking`). Person ids are
    0..P-1 in order of first appearance. Detections absent from the result were rejected.
    """
    s = settings
    cam, xy, weight, centre, usable = _prepare(keypoints, rig, s)
    rows_all = np.flatnonzero(usable)
    rows_all = rows_all[np.argsort(keypoints.frame[rows_all], kind="stable")]
    frame_of = keypoints.frame[rows_all]
    pi, pj, pc = bout_pair_costs(rig, frame_of, cam[rows_all], xy[rows_all], weight[rows_all], centre[rows_all], s)
    by_frame = np.argsort(frame_of[pi], kind="stable")
    pi, pj, pc = pi[by_frame], pj[by_frame], pc[by_frame]
    starts = np.flatnonzero(np.diff(np.concatenate([[-1], frame_of]))) if len(frame_of) else np.zeros(0, int)
    stops = np.append(starts[1:], len(frame_of))
    pair_lo = np.searchsorted(pi, starts)  # pairs sorted by frame, hence by their first row's position
    pair_hi = np.searchsorted(pi, stops)
    track_ids = keypoints.track_id
    P_all = rig.projection_matrices()
    tracker = Tracker(s, up=rig_up(rig))
    records: list[Record] = []
    for lo, hi, plo, phi in zip(starts, stops, pair_lo, pair_hi):
        frame = int(frame_of[lo])
        rows = rows_all[lo:hi]
        det = FrameDetections(rows, cam[rows], xy[rows], weight[rows], centre[rows])
        cost = np.full((hi - lo, hi - lo), np.inf)
        cost[pi[plo:phi] - lo, pj[plo:phi] - lo] = pc[plo:phi]
        cost[pj[plo:phi] - lo, pi[plo:phi] - lo] = pc[plo:phi]
        keys = list(zip(det.cam.tolist(), track_ids[rows].tolist()))
        labels = np.array([tracker.linked(k) for k in keys], np.int64)
        groups = build_groups(rig, det, s, cost, _identity_prior(labels, s.max_epipolar_px), P_all)
        multi = [g for g in groups if len(g.members) >= s.min_views]
        taken: dict[int, set[int]] = {}
        new: list[Record] = []
        linked = tracker.link(frame, [g.joints_m for g in multi], [labels[g.members] for g in multi])
        for g, track in zip(multi, linked):
            for k, m in enumerate(g.members):
                new.append((frame, track, int(det.cam[m]), int(rows[m]), len(g.members),
                            float(g.epipolar_px[k]), float(g.view_error_px[k])))
                taken.setdefault(int(det.cam[m]), set()).add(track.key)
        singles = np.array([int(g.members[0]) for g in groups if len(g.members) < s.min_views], np.int64)
        if len(singles):
            for m, track in _attach_single_views(frame, singles, det, labels, P_all, tracker, taken, s):
                new.append((frame, track, int(det.cam[m]), int(rows[m]), 1, np.nan, np.nan))
        for r in new:  # after the frame, so that a frame cannot vote for itself
            tracker.record(r[1], frame, (r[2], int(track_ids[r[3]])))
        records += new
    return _result(keypoints, rig, s, tracker, records)


def _result(keypoints: Keypoints2D, rig: Rig, s: AssociationSettings, tracker: Tracker,
            records: list[Record]) -> Association:
    """Surviving tracks -> the Association (fragments merged; one row per frame, person and camera)."""
    kept, merged = tracker.keep()
    survivor = {t.key: t.key for t in kept} | merged
    sel = [r for r in records if r[1].key in survivor]
    # A merged fragment may overlap its survivor in a few frames: the survivor's own rows (more views) win.
    sel.sort(key=lambda r: (r[0], survivor[r[1].key], r[2], r[1].key != survivor[r[1].key], -r[4]))
    dedup: list[Record] = []
    for r in sel:
        if not dedup or (dedup[-1][0], survivor[dedup[-1][1].key], dedup[-1][2]) != (r[0], survivor[r[1].key], r[2]):
            dedup.append(r)
    first: dict[int, int] = {}
    for r in dedup:
        first.setdefault(survivor[r[1].key], r[0])
    order = sorted(first, key=lambda k: (first[k], k))
    pid = {k: i for i, k in enumerate(order)}
    if s.n_persons is not None and len(order) < s.n_persons:
        raise StageError(_too_few_persons_message(keypoints, rig, len(order), s.n_persons, dedup))
    dedup.sort(key=lambda r: (r[0], pid[survivor[r[1].key]], r[2]))
    rows = np.array([r[3] for r in dedup], np.int64)
    return Association(
        frame=np.array([r[0] for r in dedup], np.int64),
        person_id=np.array([pid[survivor[r[1].key]] for r in dedup], np.int64),
        camera=np.array([rig.names[r[2]] for r in dedup], dtype=str) if dedup else np.zeros(0, str),
        row=rows,
        track_id=keypoints.track_id[rows],
        n_views=np.array([r[4] for r in dedup], np.int64),
        epipolar_error_px=np.array([r[5] for r in dedup], np.float32),
        reprojection_error_px=np.array([r[6] for r in dedup], np.float32),
    )
def _too_few_persons_message(keypoints: Keypoints2D, rig: Rig, found: int, expected: int,
                             kept: list[Record]) -> str:
    """Why fewer persons than expected could be triangulated: per camera, detections seen and associated."""
    used = {r[3] for r in kept}
    parts = []
    for name in rig.names:
        rows = np.flatnonzero(keypoints.camera == name)
        parts.append(f"{name}: {len(rows)} detections, {sum(int(r) in used for r in rows)} associated"
                     + (" (no detections at all)" if not len(rows) else ""))
    return (f"expected {expected} persons but only {found} were seen by two or more cameras "
            f"({'; '.join(parts)}). A person seen by a single camera cannot be triangulated: check that every "
            f"boxer is in view of at least two cameras of the set, and the sheet's n_boxers")
