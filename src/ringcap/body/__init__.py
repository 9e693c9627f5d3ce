"""Body model in SMPL layout: the shipped ringcap model (built from anny, CC0 assets) or official SMPL files.

Canonical body frame is SMPL's (Y up, facing +Z, left = +X); ringcap's world is Z up, so callers put the frame
change into ``global_orient`` (``Y_UP_TO_Z_UP``, ``world_global_orient``). ``global_orient`` rotates about the rest
pelvis joint and ``transl`` (m) is then added, as in SMPL. See README.md beside this file.
"""

from ringcap.body.data import BodyModelData, make_body_model_data, save_body_model
from ringcap.body.frames import Y_UP_TO_Z_UP, facing_direction, world_global_orient, world_global_orient_matrix
from ringcap.body.lbs import (BodyModel, BodyOutput, axis_angle_to_matrix, forward_numpy, rest_joints,
                              rest_vertices)
from ringcap.body.loaders import default_body_model_path, load_body_model

__all__ = [
    "BodyModel", "BodyModelData", "BodyOutput", "Y_UP_TO_Z_UP", "axis_angle_to_matrix", "default_body_model_path",
    "facing_direction", "forward_numpy", "load_body_model", "make_body_model_data", "rest_joints", "rest_vertices",
    "save_body_model", "world_global_orient", "world_global_orient_matrix",
]
