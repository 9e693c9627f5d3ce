"""The floor frame a physics run simulates in. Its own module so that the readers of the physics package (export,
dataset tables) do not import the ground stage, and so do not re-run when that stage's code changes."""

from __future__ import annotations

import numpy as np

from ringcap.ground import floor_frame, world_to_floor_of
from ringcap.physics.settings import PhysicsSettings


def simulation_frame(ground: dict, ground_path: str, settings: PhysicsSettings) -> np.ndarray:
    """(4, 4) world -> floor frame the simulation runs in: the ground stage's (``ground``, read from
    ``ground_path``), or with ``physics.floor_z_m`` set the horizontal plane z = floor_z_m, origin kept below."""
    world_to_floor = world_to_floor_of(ground, ground_path)
    if settings.floor_z_m is not None:
        origin = -world_to_floor[:3, :3].T @ world_to_floor[:3, 3]
        world_to_floor = floor_frame(np.array([0.0, 0.0, 1.0]), -settings.floor_z_m, origin)
    return world_to_floor
