"""Temporal linking of per-frame 3D groups into tracks, per-view track-id memory, attachment of 1-view detections,
track plausibility and stitching of fragments."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from ringcap.associate.settings import AssociationSettings
from ringcap.cameras import Rig

TORSO = np.array([5, 6, 11, 12])  # COCO17 shoulders and hips
ANKLES = np.array([15, 16])
LIMBS = np.array([(5, 7), (7, 9), (6, 8), (8, 10), (11, 13), (13, 15), (12, 14), (14, 16), (5, 6), (11, 12),
                  (5, 11), (6, 12)])
MAX_EXTRAPOLATION_FRAMES = 5  # beyond this, constant velocity is a guess: hold the position
VELOCITY_SMOOTHING = 0.5  # weight of the newest step in the velocity estimate (damps triangulation noise)
_BIG = 1e6
UP_AGREEMENT_DEG = 30.0  # spines within this of each other count as agreeing on "up" (people lean, stand upright)

Key = tuple[int, int]  # (rig camera index, per-view track id)


def centroid_m(joints_m: np.ndarray) -> np.ndarray:
    """(17, 3) m -> (3,) m: mean of the triangulated torso joints, else of all triangulated joints."""
    ok = np.isfinite(joints_m).all(axis=1)
    use = TORSO[ok[TORSO]] if ok[TORSO].any() else np.flatnonzero(ok)
    return joints_m[use].mean(axis=0) if len(use) else np.full(3, np.nan)


def rig_up(rig: Rig) -> np.ndarray | None:
    """The rig -> (3,) unit: the world's vertical as the cameras' mean image "up" (:meth:`Rig.mean_image_up`), or
    None when the cameras disagree (the mean of the unit vectors shorter than 0.5). Cameras tilt down at the people,
    which tilts that mean off the true vertical by their mean tilt: a world axis within ``UP_AGREEMENT_DEG`` of it
    (the usual upright calibration world, or one with z down) is taken as the vertical itself."""
    mean = rig.mean_image_up()
    if np.linalg.norm(mean) < 0.5:
        return None
    mean = mean / np.linalg.norm(mean)
    axis = int(np.argmax(np.abs(mean)))
    if abs(mean[axis]) >= np.cos(np.radians(UP_AGREEMENT_DEG)):
        return np.eye(3)[axis] * np.sign(mean[axis])
    return mean


def limbs_plausible(joints_m: np.ndarray, max_limb_m: float) -> bool | None:
    """(17, 3) m -> False if a triangulated limb is longer than ``max_limb_m`` (a mismatched group), True if the
    limbs seen are all shorter, None when no limb is triangulated."""
    ok = np.isfinite(joints_m).all(axis=1)
    limbs = LIMBS[ok[LIMBS].all(axis=1)]
    if not len(limbs):
        return None
    return not bool(np.any(np.linalg.norm(joints_m[limbs[:, 0]] - joints_m[limbs[:, 1]], axis=1) > max_limb_m))


def spine_vector_m(joints_m: np.ndarray) -> np.ndarray | None:
    """(17, 3) m -> (3,) mid-hip to mid-shoulder, m, or None where a hip or shoulder is missing."""
    hips, shoulders = joints_m[[11, 12]], joints_m[[5, 6]]
    if not (np.isfinite(hips).all() and np.isfinite(shoulders).all()):
        return None
    return shoulders.mean(axis=0) - hips.mean(axis=0)


@dataclass(frozen=True)
class AnkleLevel:
    """Where people's ankles are: ``up`` (3,) unit, ``height_m`` along it. A candidate's lowest ankle more than
    ``max_floor_clearance_m`` above it stands on nothing."""

    up: np.ndarray
    height_m: float

    @classmethod
    def estimate(cls, tracks: list[Track], min_track_frames: int) -> AnkleLevel | None:
        """From the tracks' own evidence: up = the spine direction most of the support agrees on (each track's mean
        unit spine; the one with the most rows within ``UP_AGREEMENT_DEG`` of it wins, and those are averaged: a
        rigid distractor's random "spine" is outvoted); the level = the median over tracks (each weighted by its
        rows, so a planted few-frame distractor cannot move it) of the track's median lowest ankle along up. None
        without spines or ankles."""
        directions, support = [], []
        for t in tracks:
            units = [v / np.linalg.norm(v) for v in t.spines_m if np.linalg.norm(v) > 1e-6]
            mean = np.mean(units, axis=0) if units else np.zeros(3)
            if t.frames_3d >= min_track_frames and np.linalg.norm(mean) > 1e-6:
                directions.append(mean / np.linalg.norm(mean))
                support.append(float(t.support))
        if not directions:
            return None
        d, w = np.array(directions), np.array(support)
        agree = d @ d.T >= np.cos(np.radians(UP_AGREEMENT_DEG))  # (n, n)
        best = int(np.argmax(agree.astype(float) @ w))
        up = (w[agree[best]][:, None] * d[agree[best]]).sum(axis=0)
        up = up / np.linalg.norm(up)
        levels, weights = [], []
        for t in tracks:
            ankles = [float(np.min(a @ up)) for a in t.ankles_m if a is not None]
            if t.frames_3d >= min_track_frames and ankles and t.limbs_ok >= t.limbs_bad:
                levels.append(float(np.median(ankles)))
                weights.append(float(t.support))
        if not levels:
            return None
        order = np.argsort(levels)
        cumulative = np.cumsum(np.asarray(weights)[order])
        return cls(up, levels[order[int(np.searchsorted(cumulative, 0.5 * cumulative[-1]))]])


@dataclass
class Track:
    """A person hypothesis built frame by frame. Mutable: owned by :class:`Tracker` only.

    Linking uses the ground-plane position of the torso: which torso joints a view sees moves the 3D centroid by
    decimetres in height, never much across the floor, and boxers are told apart by where they stand.
    """

    key: int
    last_frame: int
    position_m: np.ndarray  # (3,) torso centroid at last_frame
    joints_m: np.ndarray  # (17, 3) at last_frame
    velocity_m: np.ndarray = field(default_factory=lambda: np.zeros(3))  # per frame, smoothed
    frames_3d: int = 0
    support: int = 0  # rows attached
    judged: int = 0
    plausible: int = 0
    frames: set[int] = field(default_factory=set)  # frames with any row
    keys: dict[Key, int] = field(default_factory=dict)  # (camera, track id) -> rows attached
    # evidence judged at the end of the bout (against the ankle level of everyone): per 3D frame
    limb_verdicts: list[bool | None] = field(default_factory=list)
    ankles_m: list[np.ndarray | None] = field(default_factory=list)  # (k, 3) the triangulated ankles (k = 1, 2)
    spines_m: list[np.ndarray] = field(default_factory=list)  # (3,) mid-hip -> mid-shoulder
    limbs_ok: int = 0
    limbs_bad: int = 0
    path_m: dict[int, np.ndarray] = field(default_factory=dict)  # frame -> (3,) torso centroid, 3D frames only

    def predict(self, frame: int) -> tuple[np.ndarray, np.ndarray]:
        """Predicted ((3,) centroid, (17, 3) joints) at ``frame``, m."""
        shift = self.velocity_m * min(frame - self.last_frame, MAX_EXTRAPOLATION_FRAMES)
        return self.position_m + shift, self.joints_m + shift


class Tracker:
    """Links groups over frames and remembers which track each per-view track id belongs to.

    Identity memory: every (camera, track id) keeps an exponentially fading tally of the tracks its detections
    were given (memory ``id_memory_frames``); its *link* is the track with the largest tally. A link is strong
    evidence: candidates whose keys are linked to a track are matched to it within ``reid_max_distance_m`` even
    after one frame (where geometry alone allows ``max_step_m``), and get a ``vote_bonus_m`` advantage in the
    Hungarian matching of ground-plane distances. Geometry overrides a link only when it contradicts it for long
    enough to turn the tally (a per-view tracker's id swap).
    """

    def __init__(self, settings: AssociationSettings, up: np.ndarray | None = None) -> None:
        """``up`` (3,) unit: the world's vertical, along which the linking ignores distance (see :class:`Track`);
        None: full 3D distances (no vertical is known)."""
        self.settings = settings
        self._drop_up = np.eye(3) if up is None else np.eye(3) - np.outer(up, up)  # projector onto the floor
        self.tracks: list[Track] = []
        self._tally: dict[Key, dict[int, float]] = {}
        self._decay = 1.0 - 1.0 / settings.id_memory_frames

    def linked(self, key: Key) -> int:
        """Track key that a (camera, track id) is linked to, -1 if none (unknown id or never seen)."""
        tally = self._tally.get(key)
        if key[1] < 0 or not tally:
            return -1
        return max(tally, key=tally.__getitem__)

    def record(self, track: Track, frame: int, key: Key) -> None:
        """Count one row of ``key`` given to ``track`` at ``frame``."""
        track.support += 1
        track.frames.add(frame)
        if key[1] < 0:
            return
        track.keys[key] = track.keys.get(key, 0) + 1
        tally = self._tally.setdefault(key, {})
        for k in tally:
            tally[k] *= self._decay
        tally[track.key] = tally.get(track.key, 0.0) + 1.0

    def _active(self, frame: int) -> list[Track]:
        return [t for t in self.tracks if 0 < frame - t.last_frame <= self.settings.reid_max_gap_frames]

    def link(self, frame: int, joints: list[np.ndarray], labels: list[np.ndarray]) -> list[Track]:
        """Assign each 3D candidate ((17, 3) m; (V,) linked track keys of its members, -1 unknown) to a track,
        new ones as needed."""
        s = self.settings
        active = self._active(frame)
        cents = np.array([centroid_m(j) for j in joints]).reshape(-1, 3)
        assigned: list[Track | None] = [None] * len(joints)
        if active and joints:
            pred = np.array([t.predict(frame)[0] for t in active])
            dist = np.linalg.norm((cents[:, None] - pred[None]) @ self._drop_up, axis=-1)  # ground plane
            gap = frame - np.array([t.last_frame for t in active])
            gate = np.where(gap == 1, s.max_step_m, s.reid_max_distance_m)
            keys = np.array([t.key for t in active])
            share = np.array([[np.mean(lab == k) if len(lab) else 0.0 for k in keys] for lab in labels])
            share = share.reshape(len(joints), len(active))
            ok = np.isfinite(dist) & ((dist <= gate[None]) | ((share >= 0.5) & (dist <= s.reid_max_distance_m)))
            r, c = linear_sum_assignment(np.where(ok, dist - s.vote_bonus_m * share, _BIG))
            for i, j in zip(r, c):
                if ok[i, j]:
                    assigned[i] = active[j]
        out: list[Track] = []
        for i, (j3, cen) in enumerate(zip(joints, cents)):
            track = assigned[i]
            if track is None:
                track = Track(key=len(self.tracks), last_frame=frame, position_m=cen, joints_m=j3)
                self.tracks.append(track)
            else:
                step = (cen - track.position_m) / (frame - track.last_frame)
                a = VELOCITY_SMOOTHING if track.frames_3d > 1 else 1.0
                track.velocity_m = a * step + (1 - a) * track.velocity_m
                track.position_m, track.joints_m, track.last_frame = cen, j3, frame
            track.frames_3d += 1
            if np.all(np.isfinite(cen)):
                track.path_m[frame] = cen
            verdict = limbs_plausible(j3, s.max_limb_m)
            track.limb_verdicts.append(verdict)
            track.limbs_ok += verdict is True
            track.limbs_bad += verdict is False
            ankles = j3[ANKLES][np.isfinite(j3[ANKLES]).all(axis=1)]
            track.ankles_m.append(ankles if len(ankles) else None)
            if (spine := spine_vector_m(j3)) is not None:
                track.spines_m.append(spine)
            out.append(track)
        return out

    def candidates_for_view(self, frame: int, taken: set[int]) -> list[Track]:
        """Tracks that may receive a 1-view detection of a camera at ``frame``: seen now or recently, not ``taken``
        (those that already hold a detection of that camera in this frame)."""
        return [t for t in self.tracks
                if 0 <= frame - t.last_frame <= self.settings.reid_max_gap_frames and t.key not in taken]

    def judge(self) -> AnkleLevel | None:
        """Count each track's plausible 3D frames (``judged``, ``plausible``): limbs of human length and, unless
        ``max_floor_clearance_m`` is None, the lower ankle within it of the ankle level (``floor_z_m``'s plane, or
        :meth:`AnkleLevel.estimate`'s). Returns the level used (None: not known, ankles not judged)."""
        s = self.settings
        level = (AnkleLevel(np.array([0.0, 0.0, 1.0]), s.floor_z_m) if s.floor_z_m is not None
                 else AnkleLevel.estimate(self.tracks, s.min_track_frames))
        for t in self.tracks:
            t.judged = t.plausible = 0
            for limbs, ankles in zip(t.limb_verdicts, t.ankles_m):
                verdict = limbs
                if limbs is not False and s.max_floor_clearance_m is not None and ankles is not None \
                        and level is not None:
                    verdict = float(np.min(ankles @ level.up)) - level.height_m <= s.max_floor_clearance_m
                if verdict is not None:
                    t.judged += 1
                    t.plausible += int(verdict)
        return level

    def _good(self, track: Track) -> bool:
        s = self.settings
        return track.frames_3d >= s.min_track_frames and (
            track.judged == 0 or track.plausible / track.judged >= s.min_plausible_fraction)

    def keep(self) -> tuple[list[Track], dict[int, int]]:
        """Tracks that survive the bout, and fragments merged into them (fragment key -> surviving key).

        Survivors: long enough, plausible, the best ``n_persons`` by support. Then, in order of support, every
        other track that shares per-view track ids with a survivor and co-occurs with it in at most
        ``max(2, 10 %)`` of its frames is merged into the survivor it shares most rows with (a person whose track
        broke, e.g. through an occlusion longer than ``reid_max_gap_frames``). With ``n_persons``, a good track that
        shares no ids (2D sources without per-view identities) is merged by time instead: into the survivor it
        co-occurs with as little, whose path it continues most closely (see :func:`continuation_gap_m`) -- a boxer
        who left every view for seconds is the same boxer when he comes back, not a third person to drop. Without
        ``n_persons`` the tracks that merge nowhere and are good survive on their own.
        """
        s = self.settings
        self.judge()
        good = sorted((t for t in self.tracks if self._good(t)), key=lambda t: (-t.support, t.key))
        kept = good[: s.n_persons] if s.n_persons is not None else []
        merged: dict[int, int] = {}
        rest = sorted((t for t in self.tracks if t not in kept), key=lambda t: (-t.support, t.key))
        for t in rest:
            if t.judged and t.plausible / t.judged < s.min_plausible_fraction:
                continue  # a distractor's track, whatever ids it carries
            best, best_rows = None, 0
            for k in kept:
                shared = sum(min(n, k.keys.get(key, 0)) for key, n in t.keys.items())
                overlap = len(t.frames & k.frames)
                if shared > best_rows and overlap <= max(2, 0.1 * len(t.frames)):
                    best, best_rows = k, shared
            if best is None and s.n_persons is not None and self._good(t):
                best = self._continued_by_time(t, kept)
            if best is not None:
                merged[t.key] = best.key
                best.frames |= t.frames
                best.support += t.support
                best.path_m.update({f: c for f, c in t.path_m.items() if f not in best.path_m})
                for key, n in t.keys.items():
                    best.keys[key] = best.keys.get(key, 0) + n
            elif s.n_persons is None and self._good(t):
                kept.append(t)
        return kept, merged

    def _continued_by_time(self, track: Track, kept: list[Track]) -> Track | None:
        """The survivor ``track`` continues: co-occurring in at most ``max(2, 10 %)`` of its frames, with the
        smallest :func:`continuation_gap_m` within what ``max_step_m`` per frame allows; None if none."""
        best, best_gap = None, np.inf
        for k in kept:
            if len(track.frames & k.frames) > max(2, 0.1 * len(track.frames)):
                continue
            gap = continuation_gap_m(k.path_m, track.path_m, self.settings.max_step_m)
            if gap < best_gap:
                best, best_gap = k, gap
        return best


def continuation_gap_m(survivor: dict[int, np.ndarray], fragment: dict[int, np.ndarray], max_step_m: float
                       ) -> float:
    """How far (m, 3D: no "up" assumed) ``fragment``'s path (frame -> (3,) centroid) starts from where ``survivor``
    left off, or ends from where it resumes: the smaller over the fragment's two ends; inf where no end of the
    survivor is near in time or the distance exceeds ``max_step_m`` per frame of the gap."""
    if not survivor or not fragment:
        return float("inf")
    s_frames = np.array(sorted(survivor))
    best = float("inf")
    for end, before in ((min(fragment), True), (max(fragment), False)):
        side = s_frames[s_frames < end] if before else s_frames[s_frames > end]
        if not len(side):
            continue
        other = int(side.max() if before else side.min())
        dist = float(np.linalg.norm(fragment[end] - survivor[other]))
        if dist <= max_step_m * abs(end - other):
            best = min(best, dist)
    return best
