"""Planes ``n . x + d = 0`` (unit normal n, offset d in m): parsing a sheet's floor, a robust fit, the floor frame."""

from __future__ import annotations

import numpy as np

from ringcap.errors import ConfigError


def parse_floor(text: str, where: str = "floor") -> tuple[np.ndarray, float]:
    """A sheet's ``floor`` cell -> (unit normal (3,), offset d m) of ``n . x + d = 0`` in the calibration's world.

    ``z=<m>``: the horizontal plane at that height (normal +Z); ``nx,ny,nz,d``: the plane itself (n is normalised
    and d scaled with it).
    """
    cell = text.strip().replace(" ", "")
    try:
        if cell.lower().startswith("z="):
            return np.array([0.0, 0.0, 1.0]), -float(cell[2:])
        values = np.array([float(v) for v in cell.split(",")])
    except ValueError:
        raise ConfigError(f"{where}: expected `z=<m>` or `nx,ny,nz,d`, got {text!r}") from None
    if values.shape != (4,) or not np.all(np.isfinite(values)) or np.linalg.norm(values[:3]) < 1e-9:
        raise ConfigError(f"{where}: expected `z=<m>` or four finite numbers `nx,ny,nz,d` (n not zero), got {text!r}")
    scale = float(np.linalg.norm(values[:3]))
    return values[:3] / scale, float(values[3] / scale)


def fit_plane_lsq(points: np.ndarray) -> tuple[np.ndarray, float, np.ndarray, np.ndarray]:
    """Least-squares plane through (N, 3) m points -> (unit normal (3,), d m, spread (3,) m: the points' standard
    deviations along their principal axes, largest first (the last along the normal), axes (3, 3): those axes)."""
    centre = points.mean(axis=0)
    _, s, vt = np.linalg.svd(points - centre, full_matrices=False)
    normal = vt[2]
    return normal, -float(normal @ centre), s / np.sqrt(len(points)), vt


def ransac_plane(points: np.ndarray, up: np.ndarray, threshold_m: float, iterations: int, max_angle_deg: float,
                 rng: np.random.Generator) -> np.ndarray:
    """(N, 3) m points -> (N,) bool inliers of the plane with the most points within ``threshold_m``, among the
    planes through 3 random points whose normal lies within ``max_angle_deg`` of ``up`` (3,) (ties: the smaller
    summed distance). All False when no hypothesis qualifies."""
    n = len(points)
    best = np.zeros(n, dtype=bool)
    best_score = (0, -np.inf)
    cos_max = np.cos(np.radians(max_angle_deg))
    for _ in range(iterations):
        a, b, c = points[rng.choice(n, 3, replace=False)]
        normal = np.cross(b - a, c - a)
        norm = np.linalg.norm(normal)
        if norm < 1e-9:
            continue
        normal /= norm
        if abs(normal @ up) < cos_max:
            continue
        dist = np.abs((points - a) @ normal)
        inliers = dist < threshold_m
        score = (int(inliers.sum()), -float(dist[inliers].sum()))
        if score > best_score:
            best, best_score = inliers, score
    return best


def floor_frame(normal: np.ndarray, d: float, centre: np.ndarray) -> np.ndarray:
    """The (4, 4) rigid transform world -> floor frame of plane ``n . x + d = 0``: z along n, the floor at z = 0,
    the origin where the plane's normal through ``centre`` (3,) m meets it, x the world x axis projected onto the
    plane (the world y axis when x is nearly normal to it)."""
    normal = normal / np.linalg.norm(normal)
    origin = centre - (normal @ centre + d) * normal
    axis = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    ex = axis - (axis @ normal) * normal
    ex /= np.linalg.norm(ex)
    rot = np.stack([ex, np.cross(normal, ex), normal])  # rows: the floor axes in world coordinates
    out = np.eye(4)
    out[:3, :3] = rot
    out[:3, 3] = -rot @ origin
    return out


def angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    """Angle between two directions (3,), degrees."""
    cos = float(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)))
    return float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))
