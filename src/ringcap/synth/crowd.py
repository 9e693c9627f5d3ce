"""People outside the ropes: corner crew, officials and spectators standing or slowly walking on the hall floor
just outside the ring's platform, watching the ring.

Each person has a slot on a square around the ring (Chebyshev distance ``ring_half_m`` + 0.85-1.4 m, the platform
ending at ``ring_half_m`` + 0.5), the first at the red corner behind its post; slots are spread evenly around the
ring so nobody's walk reaches a neighbour's. About half of them stand (swaying a little, looking around), the others
walk back and forth along the ring side at 0.3-0.5 m/s, on the walking body of :mod:`ringcap.synth.referee`.
Lengths m, angles rad, times s.
"""

from __future__ import annotations

import numpy as np

from ringcap.synth import motion as mo
from ringcap.synth.referee import finish_walker, walking_body

DISTANCE_BEYOND_ROPES_M = (0.85, 1.4)  # stance centre's Chebyshev distance beyond ring_half_m
WALK_SPEED_MPS = (0.3, 0.5)  # peak speed of a walker's back-and-forth
WALK_HALF_RANGE_M = (0.5, 1.2)
KEEP_APART_M = 0.7  # walkers' ranges end this far short of the midway to the neighbour's slot
MAX_OUTSIDE = 8


def square_point(arc_m: np.ndarray, half_m: float | np.ndarray) -> np.ndarray:
    """(T,) m arc length along the square of half-size ``half_m`` (counter-clockwise, 0 at (half, -half))
    -> (T, 2) m points on it."""
    side = np.floor(arc_m / (2 * half_m)) % 4
    u = arc_m - np.floor(arc_m / (2 * half_m)) * 2 * half_m - half_m
    h = np.broadcast_to(half_m, np.shape(arc_m))
    side = side[..., None]
    return np.select([side == 0, side == 1, side == 2], [np.stack([h, u], -1), np.stack([-u, h], -1),
                                                         np.stack([-h, -u], -1)], np.stack([u, -h], -1))


def outside_motion(shapes: tuple[mo.BoxerShape, ...], n_frames: int, fps: float, rng: np.random.Generator,
                   ring_half_m: float, floor_z_m: float) -> tuple[mo.BoxerMotion, ...]:
    """Motions of ``len(shapes)`` (<= MAX_OUTSIDE) people outside the ropes, feet on the hall floor ``floor_z_m``."""
    n = len(shapes)
    if n > MAX_OUTSIDE:
        raise ValueError(f"at most {MAX_OUTSIDE} people outside the ring, got {n}")
    t = np.arange(n_frames) / fps
    ref_half = ring_half_m + float(np.mean(DISTANCE_BEYOND_ROPES_M))
    perimeter = 8 * ref_half
    spacing = perimeter / max(n, 1)
    out = []
    for k, shape in enumerate(shapes):
        half = ring_half_m + rng.uniform(*DISTANCE_BEYOND_ROPES_M)
        # slot 0 at the red corner (+x, +y) behind its post, the others evenly spaced with some jitter
        slot = (2 * ref_half + k * spacing + (rng.uniform(-0.15, 0.15) * spacing if k else 0.0)) * half / ref_half
        walks = k > 0 and rng.uniform() < 0.5
        arc = np.full(n_frames, slot)
        speed = np.zeros(n_frames)
        if walks:
            amplitude = min(rng.uniform(*WALK_HALF_RANGE_M), max(0.0, 0.5 * spacing - KEEP_APART_M))
            omega = rng.uniform(*WALK_SPEED_MPS) / max(amplitude, 1e-6)
            phase = rng.uniform(0, 2 * np.pi)
            arc = slot + amplitude * np.sin(omega * t + phase)
            speed = amplitude * omega * np.cos(omega * t + phase)
        centre = mo._smooth(square_point(arc, half), fps, 0.5)
        # face the ring's centre, looking around; a walker turns toward where he goes
        look = 0.25 * np.sin(2 * np.pi * rng.uniform(0.05, 0.1) * t + rng.uniform(0, 2 * np.pi))
        turn = -1.1 * np.clip(speed / WALK_SPEED_MPS[1], -1.0, 1.0)
        facing = np.unwrap(np.arctan2(-centre[:, 1], -centre[:, 0])) + mo._smooth(look + turn, fps, 0.5)
        sway = 3 * mo.DEG * np.sin(2 * np.pi * rng.uniform(0.15, 0.3) * t + rng.uniform(0, 2 * np.pi))
        out.append(finish_walker(walking_body(shape, centre, facing, fps, floor_z_m, sway_rad=sway), t))
    return tuple(out)
