"""Who is who in the ring: the boxers, the referee and anyone else, told apart by how they move in 3D.

The association keeps every person in the ring (the sheet's ``n_boxers + referees``), each with an id of his own;
this module names their roles from behaviour, which holds in any calibration's world and any outfit:

* boxers fight each other: of all sets of ``n_boxers`` persons, the boxers are the set whose members stay closest
  to each other and face each other (for each co-present frame, the horizontal distance between the pelvises, and
  how squarely each faces the other: the torso's forward direction against the direction to the other);
* the referee circles the pair at a distance and watches them, but the boxers do not face him: among the rest, the
  ``referees`` persons seen in most frames are referees (the association already dropped those outside the ring
  when it kept the best-supported ``n_in_ring`` tracks);
* anyone left is ``other``; those standing outside the ring are then dropped (:mod:`ringcap.triangulate.ring`),
  which matters where ``association.n_persons`` keeps more persons than the ring holds.

The vertical comes from the people themselves (their mean pelvis-to-shoulders direction), not from the world's z.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from itertools import combinations

import numpy as np

from ringcap.io.ground_truth import ROLE_BOXER as BOXER
from ringcap.io.ground_truth import ROLE_OTHER as OTHER
from ringcap.io.ground_truth import ROLE_REFEREE as REFEREE
from ringcap.joints import COCO17
from ringcap.posture import pelvis as pelvis_of
from ringcap.posture import spine_up
from ringcap.triangulate.stage import Joints3D

FACING_WEIGHT_M = 0.5  # one unit of mutual facing (cosine, -1..1) is worth this much pelvis distance, m
MIN_SHARED_FRAMES = 5  # a pair seen together in fewer frames is scored as apart

_L_SHOULDER, _R_SHOULDER = COCO17.index("left_shoulder"), COCO17.index("right_shoulder")


@dataclass(frozen=True)
class RoleAssignment:
    """roles (P,) each 'boxer', 'referee' or 'other'; pair_distance_m (P, P) median horizontal pelvis distance
    over co-present frames (inf where fewer than :data:`MIN_SHARED_FRAMES`); pair_facing (P, P) mean mutual facing
    (cosine; NaN there); frames (P,) frames each person is present in."""

    roles: tuple[str, ...]
    pair_distance_m: np.ndarray
    pair_facing: np.ndarray
    frames: np.ndarray

    def to_json(self, person_ids: np.ndarray) -> dict[str, object]:
        """Per person id: role, frames, and its distance and facing to each other person (m, cosine)."""
        def value(x: float) -> float | None:
            return float(x) if np.isfinite(x) else None

        out: dict[str, object] = {}
        for p, pid in enumerate(person_ids):
            others = {str(int(person_ids[q])): {"distance_m": value(self.pair_distance_m[p, q]),
                                                "facing": value(self.pair_facing[p, q])}
                      for q in range(len(person_ids)) if q != p}
            out[str(int(pid))] = {"role": self.roles[p], "frames": int(self.frames[p]), "others": others}
        return out


def assign_roles(points: np.ndarray, n_boxers: int, n_referees: int,
                 outside: np.ndarray | None = None) -> RoleAssignment:
    """points (T, P, 17, 3) m COCO17 joints (NaN missing) -> each person's role.

    With ``P <= n_boxers`` everyone is a boxer. Otherwise the boxers are the ``n_boxers`` persons with the lowest
    mean pair score (median pelvis distance less :data:`FACING_WEIGHT_M` x mutual facing), the referees the next
    ``n_referees`` by frames present, those inside the ring first where ``outside`` (P,) bool says who stands
    outside it (:mod:`ringcap.triangulate.ring`: an association that keeps more persons than the ring holds must
    not make a spectator the referee), the rest :data:`OTHER`.
    """
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 4 or points.shape[2:] != (len(COCO17), 3):
        raise ValueError(f"points must be (T, P, 17, 3), got {points.shape}")
    if n_boxers < 1 or n_referees < 0:
        raise ValueError(f"n_boxers must be >= 1 and n_referees >= 0, got {n_boxers}, {n_referees}")
    n_persons = points.shape[1]
    pelvis = pelvis_of(points)
    up, _ = spine_up(points)
    if up is None:  # nobody's hips and shoulders seen together: the calibration's z
        up = np.array([0.0, 0.0, 1.0])
    present = np.isfinite(pelvis).all(axis=-1)
    frames = present.sum(axis=0)

    def horizontal(v: np.ndarray) -> np.ndarray:
        return v - (v @ up)[..., None] * up

    across = horizontal(points[:, :, _L_SHOULDER] - points[:, :, _R_SHOULDER])
    forward = np.cross(across, up)  # left-to-right shoulder line x up: the chest's direction
    forward /= np.linalg.norm(forward, axis=-1, keepdims=True) + 1e-12
    distance = np.full((n_persons, n_persons), np.inf)
    facing = np.full((n_persons, n_persons), np.nan)
    for p, q in combinations(range(n_persons), 2):
        both = present[:, p] & present[:, q] & np.isfinite(forward[:, p]).all(-1) & np.isfinite(forward[:, q]).all(-1)
        if both.sum() < MIN_SHARED_FRAMES:
            continue
        gap = horizontal(pelvis[both, q] - pelvis[both, p])
        length = np.linalg.norm(gap, axis=-1)
        towards = gap / (length[:, None] + 1e-12)
        mutual = 0.5 * (np.sum(forward[both, p] * towards, -1) - np.sum(forward[both, q] * towards, -1))
        distance[p, q] = distance[q, p] = float(np.median(length))
        facing[p, q] = facing[q, p] = float(np.mean(mutual))
    score = distance - FACING_WEIGHT_M * np.nan_to_num(facing, nan=0.0)
    if n_persons <= n_boxers:
        boxers: tuple[int, ...] = tuple(range(n_persons))
    elif n_boxers == 1:
        boxers = (int(np.argmax(frames)),)
    else:
        boxers = min(combinations(range(n_persons), n_boxers),
                     key=lambda group: (np.mean([score[a, b] for a, b in combinations(group, 2)]),
                                        -sum(frames[list(group)])))
    beyond = np.zeros(n_persons, bool) if outside is None else np.asarray(outside, bool)
    if beyond.shape != (n_persons,):
        raise ValueError(f"outside must be ({n_persons},) bool, got {beyond.shape}")
    rest = sorted((p for p in range(n_persons) if p not in boxers), key=lambda p: (bool(beyond[p]), -frames[p], p))
    roles = [OTHER] * n_persons
    for p in boxers:
        roles[p] = BOXER
    for p in rest[:n_referees]:
        roles[p] = REFEREE
    return RoleAssignment(tuple(roles), distance, facing, frames)


def with_roles(joints: Joints3D, n_boxers: int, n_referees: int,
               outside: np.ndarray | None = None) -> tuple[Joints3D, RoleAssignment]:
    """The triangulation with each person's role (:func:`assign_roles` on its joints) -> (joints, assignment)."""
    assignment = assign_roles(joints.points, n_boxers, n_referees, outside)
    return replace(joints, role=assignment.roles), assignment


@dataclass(frozen=True)
class BetweenEvent:
    """Frames (first, last; indices into the joints' frame grid) where ``person``, not a boxer, stands between the
    two ``boxers`` (a referee breaking a clinch). From :data:`BETWEEN_CONTEXT_FRAMES` frames before to as many
    after: ``moved_m`` how far each boxer's pelvis moved (m), ``crossed_m`` how far each is from where the *other*
    was (m). Ids kept: each boxer ends nearer his own place than the other's; ``swap_likely`` otherwise."""

    person: int
    first: int
    last: int
    boxers: tuple[int, int]
    moved_m: tuple[float, float]
    crossed_m: tuple[float, float]

    @property
    def swap_likely(self) -> bool:
        return sum(self.crossed_m) < sum(self.moved_m)


BETWEEN_LATERAL_M = 0.5  # a person this close to the line between the boxers' pelvises, and between them, is there
BETWEEN_CONTEXT_FRAMES = 5  # frames before and after an event that show where the boxers were


def between_events(points: np.ndarray, roles: tuple[str, ...], min_frames: int = 3) -> list[BetweenEvent]:
    """points (T, P, 17, 3) m, roles (P,) -> the stretches of at least ``min_frames`` frames where a non-boxer's
    pelvis lies between the two boxers' (along their line, within :data:`BETWEEN_LATERAL_M` of it), with how far
    each boxer's pelvis moved from just before to just after, and how far it ends from where the other boxer was
    (an id handed over in the break puts each boxer where the other was)."""
    boxers = [p for p, r in enumerate(roles) if r == BOXER]
    if len(boxers) != 2:
        return []
    a, b = boxers
    pelvis = pelvis_of(np.asarray(points, dtype=np.float64))
    axis = pelvis[:, b] - pelvis[:, a]
    length2 = np.sum(axis * axis, axis=-1)
    events: list[BetweenEvent] = []
    for p, role in enumerate(roles):
        if role == BOXER:
            continue
        rel = pelvis[:, p] - pelvis[:, a]
        with np.errstate(invalid="ignore", divide="ignore"):
            along = np.sum(rel * axis, axis=-1) / length2
            lateral = np.linalg.norm(rel - along[:, None] * axis, axis=-1)
            inside = (along > 0.0) & (along < 1.0) & (lateral < BETWEEN_LATERAL_M)
        edges = np.flatnonzero(np.diff(np.concatenate([[0], inside.astype(np.int8), [0]])))
        for start, stop in zip(edges[::2], edges[1::2]):
            if stop - start < min_frames:
                continue
            before = max(start - BETWEEN_CONTEXT_FRAMES, 0)
            after = min(stop - 1 + BETWEEN_CONTEXT_FRAMES, len(pelvis) - 1)
            def gap(k: int, j: int) -> float:
                return float(np.linalg.norm(pelvis[after, k] - pelvis[before, j]))

            events.append(BetweenEvent(p, int(start), int(stop - 1), (a, b), (gap(a, a), gap(b, b)),
                                       (gap(a, b), gap(b, a))))
    return events
