"""What triangulated COCO-17 joints say about a person's posture, in any world frame: the mid-hip point and the
people's "up" (their mean spine direction). Shared by the ground stage (the floor's normal) and the roles (the
horizontal plane the people move in). ``points`` are (T, P, 17, 3) m, NaN where missing."""

from __future__ import annotations

import numpy as np

from ringcap.joints import COCO17

HIPS = (COCO17.index("left_hip"), COCO17.index("right_hip"))
SHOULDERS = (COCO17.index("left_shoulder"), COCO17.index("right_shoulder"))


def pelvis(points: np.ndarray) -> np.ndarray:
    """(T, P, 3) m mid-hip point (NaN where a hip is missing)."""
    return points[:, :, list(HIPS)].mean(axis=2)


def spine_up(points: np.ndarray) -> tuple[np.ndarray | None, int]:
    """The people's mean spine direction (pelvis -> neck, the mid-shoulder point) -> (unit (3,) or None, number of
    person-frames it averages)."""
    spine = points[:, :, list(SHOULDERS)].mean(axis=2) - pelvis(points)
    spine = spine[np.all(np.isfinite(spine), axis=-1)]
    length = np.linalg.norm(spine, axis=-1)
    spine = spine[length > 1e-6] / length[length > 1e-6, None]
    if len(spine) == 0:
        return None, 0
    mean = spine.mean(axis=0)
    return (mean / np.linalg.norm(mean) if np.linalg.norm(mean) > 1e-6 else None), len(spine)
