"""Ground stage: the floor plane of a bout (sheet or standing feet) and the floor frame the physics runs in.

Door: :func:`estimate_ground` (triangulated COCO-17 joints -> :class:`Ground`), :func:`read_joints3d`,
:func:`parse_floor` (a sheet's ``floor`` cell).
"""

from ringcap.ground.feet import body_foot_reference
from ringcap.ground.io import read_joints3d
from ringcap.ground.plane import floor_frame, parse_floor
from ringcap.ground.settings import GroundSettings
from ringcap.ground.stage import KIND, Ground, PersonFeet, estimate_ground
from ringcap.io.floor import read_floor_plane, world_to_floor_of

__all__ = ["Ground", "GroundSettings", "KIND", "PersonFeet", "body_foot_reference", "estimate_ground",
           "floor_frame", "parse_floor", "read_floor_plane", "read_joints3d", "world_to_floor_of"]
