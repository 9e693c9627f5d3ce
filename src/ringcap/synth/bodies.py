"""Bodies: seeded shapes (betas) from the body model, their rest joints, and their looks for rendering, for the
boxers and for the other people of a bout (the referee, people outside the ropes)."""

from __future__ import annotations

import numpy as np

from ringcap.body import BodyModelData, rest_joints, rest_vertices
from ringcap.physics.humanoid import person_body
from ringcap.synth.motion import ARM_JOINTS, TORSO_JOINTS, BoxerShape
from ringcap.synth.scene import SKIN_TONES, BoxerLook, Outfit

N_BETAS = 10
BETA_STD = (0.8, 0.8, 0.6, 0.5, 0.4, 0.3, 0.2, 0.2, 0.2, 0.2)  # in the model's units; the first sets height
REFEREE_OUTFIT = Outfit(shirt=(0.93, 0.93, 0.93, 1.0), trousers=(0.07, 0.07, 0.09, 1.0), shoes=(0.04, 0.04, 0.04, 1.0))
# People outside the ropes: everyday clothes (no white shirt with dark trousers: that is the referee's look)
CROWD_SHIRTS = ((0.55, 0.12, 0.15, 1.0), (0.15, 0.35, 0.20, 1.0), (0.85, 0.65, 0.20, 1.0), (0.20, 0.25, 0.45, 1.0),
                (0.35, 0.35, 0.38, 1.0), (0.60, 0.40, 0.55, 1.0), (0.10, 0.10, 0.10, 1.0), (0.80, 0.45, 0.25, 1.0))
CROWD_TROUSERS = ((0.18, 0.22, 0.35, 1.0), (0.40, 0.35, 0.28, 1.0), (0.25, 0.25, 0.25, 1.0), (0.12, 0.15, 0.25, 1.0))


def make_boxers(data: BodyModelData, n_boxers: int, rng: np.random.Generator
                ) -> tuple[tuple[BoxerShape, ...], tuple[BoxerLook, ...]]:
    """Seeded shapes and looks for ``n_boxers`` boxers: distinct betas (N_BETAS,), corner colours red/blue,
    different skin tones, one orthodox and (with probability 0.5) one southpaw."""
    n_betas = min(N_BETAS, data.num_betas)
    shapes, looks = [], []
    tones = rng.permutation(len(SKIN_TONES))
    southpaw_second = bool(rng.uniform() < 0.5)
    for p in range(n_boxers):
        betas = np.clip(rng.normal(0.0, BETA_STD[:n_betas]), -2.0, 2.0)
        shape, verts = _shape(data, betas, southpaw=(p == 1 and southpaw_second))
        shapes.append(shape)
        looks.append(BoxerLook(verts, np.asarray(data.faces), np.asarray(data.weights), shape.rest_joints, p,
                               int(tones[p])))
    return tuple(shapes), tuple(looks)


def _shape(data: BodyModelData, betas: np.ndarray, southpaw: bool = False) -> tuple[BoxerShape, np.ndarray]:
    """A body of ``betas`` (S,) and its rest vertices (V, 3) m."""
    verts = rest_vertices(data, betas)
    joints = rest_joints(data, betas)
    # the sole is the lowest vertex of the feet (the rest pose stands upright)
    ankle_height = float(np.mean(joints[[7, 8], 1]) - verts[:, 1].min())
    ends, radii = part_capsules(verts, joints, np.asarray(data.weights))
    arm_ends, arm_radii = part_capsules(verts, joints, np.asarray(data.weights), ARM_JOINTS, round_limbs=True)
    return (BoxerShape(betas, joints, ankle_height, southpaw, ends, radii, arm_ends, arm_radii,
                       humanoid=person_body(data, betas)), verts)


def part_capsules(verts: np.ndarray, joints: np.ndarray, weights: np.ndarray,
                   which: tuple[int, ...] = TORSO_JOINTS, round_limbs: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Capsules across the torso (or along the arms) for body-to-body proximity: rest vertices (V, 3) m, rest
    joints (24, 3) m and skinning weights (V, 24) -> end points (K, 2, 3) m relative to each of the K joints
    ``which`` (default ``TORSO_JOINTS``; canonical frame: Y up, facing +Z) and radii (K,) m. The arms
    (``ARM_JOINTS``) lie along X in the rest pose too, so the same fit gives their capsules; ``round_limbs`` takes
    the larger of the up-down and front-back half extents as the radius (a limb is round, a torso deeper than it
    is thick is not).

    A joint's capsule is fitted to the vertices whose largest weight is that joint: its axis runs across the body
    (canonical X) through the middle of their up-down and front-back extents (2nd-98th percentiles), its radius is
    half the front-back extent, so the capsule reaches the chest's and belly's front (which a sphere centred on the
    spine joint misses by ~7 cm), and its ends are their side-to-side extent inset by the radius.
    """
    owner = weights.argmax(axis=1)
    ends = np.zeros((len(which), 2, 3))
    radii = np.zeros(len(which))
    for k, j in enumerate(which):
        lo, hi = np.percentile(verts[owner == j] - joints[j], [2.0, 98.0], axis=0)
        centre = 0.5 * (lo + hi)
        radii[k] = 0.5 * (max(hi[1] - lo[1], hi[2] - lo[2]) if round_limbs else hi[2] - lo[2])
        half = max(0.0, 0.5 * (hi[0] - lo[0]) - radii[k])  # a narrow part (the head) is a sphere
        ends[k] = centre + np.outer([-1.0, 1.0], [half, 0.0, 0.0])
    return ends, radii


def make_people(data: BodyModelData, roles: tuple[str, ...], rng: np.random.Generator
                ) -> tuple[tuple[BoxerShape, ...], tuple[BoxerLook, ...]]:
    """Seeded shapes and looks of the people who are not boxers, one per entry of ``roles`` ('referee': white
    shirt, dark trousers, black shoes; 'other': a shirt and trousers from the crowd's palettes). Betas are drawn as
    the boxers' (the body model's range)."""
    n_betas = min(N_BETAS, data.num_betas)
    shapes, looks = [], []
    for role in roles:
        betas = np.clip(rng.normal(0.0, BETA_STD[:n_betas]), -2.0, 2.0)
        tone = int(rng.integers(len(SKIN_TONES)))
        outfit = REFEREE_OUTFIT if role == "referee" else Outfit(
            CROWD_SHIRTS[int(rng.integers(len(CROWD_SHIRTS)))], CROWD_TROUSERS[int(rng.integers(len(CROWD_TROUSERS)))],
            (0.12, 0.09, 0.07, 1.0))
        shape, verts = _shape(data, betas)
        shapes.append(shape)
        looks.append(BoxerLook(verts, np.asarray(data.faces), np.asarray(data.weights), shape.rest_joints, -1, tone,
                               outfit))
    return tuple(shapes), tuple(looks)
