"""Per-view multi-person tracking that keeps identities through crossings, clinches and occlusion.

Design (and why). The poster tracks by segmentation with XMem's short- and long-term memories; XMem weights cannot
ship here, and the scene has few, well-separated-in-colour persons (two boxers in red and blue corner colours), so
the tracker keeps XMem's idea -- an appearance memory that outlives occlusions -- with cheap parts:

* motion: a constant-velocity Kalman filter per track on (cx, cy, w, h) predicts where each box goes; IoU with the
  prediction is the short-term cue (good while persons are apart, ambiguous when boxes overlap in a clinch);
* appearance: a hue histogram of each box's saturated pixels (trunks, gloves), with pixels shared with other boxes
  left out, compared after removing the part every known boxer shares (skin, floor); each track keeps a
  short-term memory (running mean) and a long-term one (updated only from clean, non-overlapping views, so a
  clinch never writes the other boxer's colours into it);
* assignment: Hungarian matching (scipy) on ``iou_weight * (1 - IoU) + appearance_weight * distance``, gated by
  IoU and appearance; where boxes overlap the appearance term carries the decision;
* occlusion: a confirmed track that finds no detection while its predicted box lies mostly inside another
  person's detection is hidden behind (or merged into) that person; it is carried on its prediction for up to
  ``max_coast_frames`` (reported as a box without a detection) instead of being dropped, so a boxer behind his
  opponent keeps his box and id (its velocity damped so that the prediction does not run away);
* re-identification: an unmatched detection is first compared with lost tracks by long-term appearance only
  (position-free, so a boxer re-entering after an occlusion or from across the ring gets his id back); a new id is
  born only after ``min_hits`` consecutive detections and, when ``max_tracks`` is set (the bout's persons in the ring,
  boxers and referees), only while fewer ids exist -- otherwise the best-matching lost id is revived;
* the ring: given each detection's distance from the ring's centre (:mod:`ringcap.track.ring_gate`) and a limit,
  only a track whose recent detections stand in the ring is born or revives a lost id, so the people outside the
  ropes never take one of the capped ids (they stay tentative and unreported). A confirmed track follows its
  person wherever his box reads (a boxer pushed against the ropes keeps his id).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from ringcap.errors import ConfigError
from ringcap.eval.tracking import box_coverage, box_iou
from ringcap.track.appearance import MIN_OWN_SHARE, bhattacharyya, box_histograms, without_shared
from ringcap.track.kalman import BoxKalman

INFEASIBLE = 1e6
# A detection whose box lies this much inside another's is histogrammed whole (box_histograms: too little of it is
# its own), so it shows mostly the other person: it is matched by motion alone and does not update the short-term
# memory. On a synthetic referee bout (seed 4900, cam03, the truth's boxes) a boxer passing behind his opponent
# took the opponent's colours into his short memory and then the opponent's box: boxer IDF1 0.71 (0.99 with this
# rule). Skipping the memory update alone left such boxes failing the appearance gate: single-frame pieces of
# track at the end of demo01 cam02.
MIXED_COVERAGE = 1.0 - MIN_OWN_SHARE
DUPLICATE_IOU = 0.7  # boxes overlapping this much show the same person


@dataclass(frozen=True)
class TrackerSettings:
    """Tracker parameters; frames are video frames of the camera."""

    max_tracks: int | None = None  # ids that may exist (None: the bout's persons in the ring; 0: unlimited)
    iou_weight: float = 1.0
    appearance_weight: float = 2.0
    # motion gate: a detection must overlap the predicted box this much ... (0.05 let a far spectator's small box
    # behind a clinch take a boxer's id, at IoU 0.13 with his predicted box; a lost id comes back by appearance)
    min_iou: float = 0.2
    max_appearance_distance: float = 0.6  # ... and look this much alike (Bhattacharyya, 0..1)
    reid_distance: float = 0.45  # lost track revived by appearance alone below this distance
    min_hits: int = 3  # consecutive detections before a new track is reported
    max_lost_frames: int = 300  # a lost track is forgotten after this many frames
    min_score: float = 0.3  # detections below this score never start or revive a track
    memory_rate: float = 0.1  # weight of a new clean view in the long-term appearance memory
    clean_iou: float = 0.05  # a detection overlapping another by more than this is not 'clean'
    max_coast_frames: int = 30  # a hidden confirmed track is carried on its prediction this long
    hidden_ioa: float = 0.5  # ... where this fraction of its predicted box lies inside another's detection
    coast_velocity_decay: float = 0.85  # per carried frame, of the Kalman velocity

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        if self.max_tracks is not None and self.max_tracks < 0:
            raise ConfigError(f"tracking.max_tracks must be >= 0 or null, got {self.max_tracks}")
        if self.min_hits < 1 or self.max_lost_frames < 0:
            raise ConfigError("tracking.min_hits must be >= 1 and max_lost_frames >= 0")
        if self.max_coast_frames < 0 or not 0 < self.hidden_ioa <= 1 or not 0 <= self.coast_velocity_decay <= 1:
            raise ConfigError("tracking.max_coast_frames must be >= 0, hidden_ioa in (0, 1], "
                              "coast_velocity_decay in [0, 1]")
        if not 0 < self.memory_rate <= 1:
            raise ConfigError(f"tracking.memory_rate must lie in (0, 1], got {self.memory_rate}")


@dataclass
class _Track:
    track_id: int  # -1 while tentative
    kalman: BoxKalman
    short_memory: np.ndarray
    long_memory: np.ndarray
    hits: int = 1
    last_frame: int = 0
    has_clean_view: bool = False
    coasted: int = 0  # consecutive frames carried on the prediction (hidden)
    history: list[int] = field(default_factory=list)
    ring_distances: list[float] = field(default_factory=list)  # m, of its detections (NaN: not read)
    last_box: np.ndarray = field(default_factory=lambda: np.full(4, np.nan))  # (4,) x0 y0 x1 y1 px, last seen

    def remember(self, hist: np.ndarray, clean: bool, rate: float, own: bool = True) -> None:
        """Fold a detection's histogram into the memories: the short one unless the box is mostly inside another
        (``own`` False: its pixels are the other person's), the long one only from ``clean`` views."""
        if own:
            self.short_memory = 0.5 * self.short_memory + 0.5 * hist
        if clean:
            self.long_memory = hist.copy() if not self.has_clean_view else (1 - rate) * self.long_memory + rate * hist
            self.has_clean_view = True


@dataclass(frozen=True, eq=False)
class TrackedFrame:
    """One frame's tracker output: ``ids`` (M,) track id per detection (-1: not (yet) in a confirmed track);
    ``carried_ids`` (K,) and ``carried_boxes`` (K, 4) px the hidden tracks carried on their predictions;
    ``hists`` (M, D) the detections' appearance histograms (:func:`~ringcap.track.appearance.box_histograms`)."""

    ids: np.ndarray
    carried_ids: np.ndarray
    carried_boxes: np.ndarray
    hists: np.ndarray


class Tracker:
    """Online tracker for one camera: ``update(frame_index, frame, boxes, scores)`` -> :class:`TrackedFrame`."""

    def __init__(self, settings: TrackerSettings, max_tracks: int = 0, ring_limit_m: float | None = None,
                 ring_window: int = 15) -> None:
        """``ring_limit_m``: a track whose median distance from the ring's centre over its last ``ring_window``
        detections exceeds this (m) stands outside the ring and never takes an id (None: no ring test)."""
        settings.validate()
        self.s = settings
        self.max_tracks = settings.max_tracks if settings.max_tracks is not None else max_tracks
        self.ring_limit_m = ring_limit_m
        self.ring_window = ring_window
        self.outside_tracks = 0  # tentative tracks refused an id for standing outside the ring
        self.active: list[_Track] = []  # matched recently (confirmed or tentative)
        self.lost: list[_Track] = []  # confirmed, not seen for a while
        self.next_id = 0

    def _cost(self, tracks: list[_Track], predicted: np.ndarray, boxes: np.ndarray, hists: np.ndarray,
              mixed: np.ndarray | None = None) -> np.ndarray:
        """(T, M) assignment cost of tracks to detections; ``mixed`` (M,) bool: detections whose histogram shows
        another person (see MIXED_COVERAGE), matched by motion alone (a neutral appearance term, no gate)."""
        iou = box_iou(predicted, boxes)  # (T, M)
        mem = np.stack([t.long_memory if t.has_clean_view else t.short_memory for t in tracks])
        short = np.stack([t.short_memory for t in tracks])
        ref = self._identities()
        own = without_shared(hists, ref)
        app = np.minimum(bhattacharyya(without_shared(mem, ref), own),
                         bhattacharyya(without_shared(short, ref), own))
        if mixed is not None:
            app[:, mixed] = 0.5 * self.s.max_appearance_distance
        cost = self.s.iou_weight * (1 - iou) + self.s.appearance_weight * app
        cost[(iou < self.s.min_iou) | (app > self.s.max_appearance_distance)] = INFEASIBLE
        return cost

    def update(self, frame_index: int, frame_bgr: np.ndarray, boxes: np.ndarray, scores: np.ndarray,
               ring_distances: np.ndarray | None = None) -> TrackedFrame:
        """``boxes`` (M, 4) px, ``scores`` (M,), ``ring_distances`` (M,) m each detection's distance from the
        ring's centre (NaN: not read; None: no ring test)."""
        boxes = np.asarray(boxes, np.float64).reshape(-1, 4)
        scores = np.asarray(scores, np.float64).reshape(-1)
        ring = (np.full(len(boxes), np.nan) if ring_distances is None
                else np.asarray(ring_distances, np.float64).reshape(-1))
        self._frame = frame_index
        hists = box_histograms(frame_bgr, boxes)
        pair_iou = box_iou(boxes, boxes) - np.eye(len(boxes)) if len(boxes) else np.zeros((0, 0))
        clean = np.asarray((pair_iou <= self.s.clean_iou).all(axis=1)) if len(boxes) else np.zeros(0, bool)
        cover = box_coverage(boxes, boxes) - np.eye(len(boxes)) if len(boxes) else np.zeros((0, 0))
        own = cover.max(axis=1, initial=0.0) < MIXED_COVERAGE if len(boxes) else np.zeros(0, bool)
        ids = np.full(len(boxes), -1, np.int64)
        assigned = np.zeros(len(boxes), bool)

        # 1. Active tracks (confirmed first: they win overlapping detections over tentative ones).
        self.active.sort(key=lambda t: t.track_id < 0)
        predicted = np.stack([t.kalman.predict() for t in self.active]) if self.active else np.zeros((0, 4))
        matched_tracks: set[int] = set()
        if self.active and len(boxes):
            cost = self._cost(self.active, predicted, boxes, hists, ~own)
            cost[[t.track_id < 0 for t in self.active]] += 0.5  # tentative tracks yield to confirmed ones
            rows, cols = linear_sum_assignment(cost)
            for r, c in zip(rows, cols):
                if cost[r, c] >= INFEASIBLE:
                    continue
                self._apply(self.active[r], frame_index, boxes[c], hists[c], clean[c], ring[c], own[c])
                matched_tracks.add(r)
                assigned[c] = True

        # 2. Unmatched active tracks are carried while hidden behind a detection, else go lost (confirmed) or die
        #    (tentative).
        still, carried = [], []
        for i, t in enumerate(self.active):
            if i in matched_tracks:
                still.append(t)
            elif t.track_id >= 0 and t.coasted < self.s.max_coast_frames and self._hidden(predicted[i], boxes):
                t.coasted += 1
                t.kalman.x[4:] *= self.s.coast_velocity_decay
                t.last_box = predicted[i]
                still.append(t)
                carried.append(t)
            elif t.track_id >= 0:
                t.coasted = 0
                t.kalman.stop()
                self.lost.append(t)
        self.active = still
        self.lost = [t for t in self.lost if frame_index - t.last_frame <= self.s.max_lost_frames]

        # 3. Left-over detections: give a carried (hidden) or lost id back by appearance, else start a tentative
        #    track.
        for c in np.nonzero(~assigned & (scores >= self.s.min_score))[0]:
            if self._overlaps_confirmed(boxes[c]):
                continue  # a second box on a person already tracked this frame (a split or a limb)
            # someone standing outside the ring never takes a ring id back, however alike he looks
            track = None if self._outside([ring[c]]) else self._reidentify(hists[c], carried + self.lost)
            if track is not None:
                if track in carried:
                    carried.remove(track)
                else:
                    self.lost.remove(track)
                    self.active.append(track)
                track.kalman = BoxKalman(boxes[c])
                self._apply(track, frame_index, boxes[c], hists[c], clean[c], ring[c], own[c])
            else:
                t = _Track(-1, BoxKalman(boxes[c]), hists[c].copy(), hists[c].copy(), last_frame=frame_index,
                           has_clean_view=bool(clean[c]), ring_distances=[float(ring[c])])
                t.last_box = boxes[c]
                self.active.append(t)

        # 4. A tentative track that looks like a lost one takes its id back; one with enough hits gets a new id
        #    (if one is free).
        for i, t in enumerate(self.active):
            if t.track_id >= 0:
                continue
            if self._outside(t.ring_distances):
                if t.hits == self.s.min_hits:
                    self.outside_tracks += 1
                continue
            lost = self._reidentify(t.short_memory, self.lost)
            if lost is not None:
                self.lost.remove(lost)
                lost.kalman, lost.last_frame, lost.last_box = t.kalman, t.last_frame, t.last_box
                lost.ring_distances.extend(t.ring_distances)
                lost.remember(t.short_memory, t.has_clean_view, self.s.memory_rate)
                self.active[i] = lost
            elif t.hits >= self.s.min_hits and self._id_free():
                t.track_id = self.next_id
                self.next_id += 1

        for t in self.active:
            if t.track_id >= 0 and t.last_frame == frame_index:
                ids[self._index_of(t, boxes)] = t.track_id
        # A carried box that all but repeats a detected person's box says nothing about where the hidden one is
        # (his prediction has collapsed onto the one in front): the track lives on, but reports no box.
        carried = [t for t in carried if t in self.active and not self._overlaps_confirmed(t.last_box)]
        return TrackedFrame(ids, np.array([t.track_id for t in carried], np.int64),
                            np.array([t.last_box for t in carried], np.float64).reshape(-1, 4),
                            hists)

    def _hidden(self, predicted: np.ndarray, boxes: np.ndarray) -> bool:
        """Whether ``hidden_ioa`` of the (4,) predicted box lies inside one of this frame's (M, 4) detections."""
        return len(boxes) > 0 and float(box_coverage(predicted, boxes).max()) >= self.s.hidden_ioa

    def _apply(self, t: _Track, frame_index: int, box: np.ndarray, hist: np.ndarray, clean: bool,
               ring_distance: float, own: bool = True) -> None:
        t.coasted = 0
        t.ring_distances.append(float(ring_distance))
        del t.ring_distances[:-self.ring_window]  # only the recent ones are judged
        t.kalman.update(box)
        t.hits = t.hits + 1 if t.last_frame == frame_index - 1 else 1
        t.last_frame = frame_index
        t.remember(hist, bool(clean), self.s.memory_rate, bool(own))
        t.history.append(frame_index)
        t.last_box = box

    @staticmethod
    def _index_of(t: _Track, boxes: np.ndarray) -> int:
        return int(np.argmin(np.abs(boxes - t.last_box).sum(axis=1)))

    def _overlaps_confirmed(self, box: np.ndarray) -> bool:
        """Whether the (4,) box repeats (IoU > DUPLICATE_IOU) the box of a confirmed track detected this frame."""
        live = [t.last_box for t in self.active if t.track_id >= 0 and t.last_frame == self._frame]
        return bool(live) and float(box_iou(box[None], np.stack(live)).max()) > DUPLICATE_IOU

    def _outside(self, distances: list[float]) -> bool:
        """Whether the median of the last ``ring_window`` read ``distances`` (m) lies beyond the ring's limit."""
        if self.ring_limit_m is None:
            return False
        recent = np.asarray(distances[-self.ring_window:], np.float64)
        recent = recent[~np.isnan(recent)]  # inf: read as outside (below the canvas), NaN: not read
        return bool(len(recent)) and float(np.median(recent)) > self.ring_limit_m

    def _id_free(self) -> bool:
        return self.max_tracks == 0 or self.next_id < self.max_tracks

    def _identities(self) -> np.ndarray:
        """(K, D) long-term appearance of every confirmed id seen cleanly (active or lost)."""
        mem = [t.long_memory for t in self.active + self.lost if t.track_id >= 0 and t.has_clean_view]
        return np.stack(mem) if mem else np.zeros((0, 0))

    def _reidentify(self, hist: np.ndarray, pool: list[_Track]) -> _Track | None:
        """The track of ``pool`` (carried or lost) whose long-term appearance is closest to ``hist``, if close."""
        if not pool:
            return None
        mem = np.stack([t.long_memory for t in pool])
        ref = self._identities()
        dist = bhattacharyya(without_shared(hist[None], ref), without_shared(mem, ref))[0]
        best = int(np.argmin(dist))
        # With every id in use, the person must be one of the unseen ones: take the closest even if it looks off.
        if dist[best] <= self.s.reid_distance or (not self._id_free() and dist[best] <= 2 * self.s.reid_distance):
            return pool[best]
        return None
