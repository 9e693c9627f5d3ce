"""SMPL-layout forward pass in torch: shape blend, pose blend, joint regression, kinematic chain, skinning.

Batched over frames and differentiable in float32 and float64 (the fitting stage runs LBFGS through it).
Poses are axis-angle, each joint's rotation relative to its parent, in the canonical body frame (Y up, facing +Z);
``global_orient`` rotates the body about its rest pelvis joint, then ``transl`` (m) is added, as in SMPL:
the posed pelvis joint is ``rest_joints(data, betas)[0] + transl``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from ringcap.body.data import NUM_JOINTS, BodyModelData

_SMALL_ANGLE_SQ = 1e-12


@dataclass
class BodyOutput:
    """Posed body, torch tensors in metres: vertices (B, V, 3), joints (B, 24, 3), coco17 (B, 17, 3)."""

    vertices: torch.Tensor
    joints: torch.Tensor
    coco17: torch.Tensor


def axis_angle_to_matrix(rotvec: torch.Tensor) -> torch.Tensor:
    """(..., 3) axis-angle rad -> (..., 3, 3) rotation matrices (Rodrigues; exact gradients at zero too)."""
    theta_sq = (rotvec * rotvec).sum(-1, keepdim=True)
    small = theta_sq < _SMALL_ANGLE_SQ
    safe_sq = torch.where(small, torch.ones_like(theta_sq), theta_sq)
    theta = safe_sq.sqrt()
    # sin(t)/t and (1 - cos t)/t^2, by their Taylor series near zero where the ratios are 0/0.
    a = torch.where(small, 1.0 - theta_sq / 6.0, torch.sin(theta) / theta)
    b = torch.where(small, 0.5 - theta_sq / 24.0, (1.0 - torch.cos(theta)) / safe_sq)
    x, y, z = rotvec.unbind(-1)
    zero = torch.zeros_like(x)
    k = torch.stack([zero, -z, y, z, zero, -x, -y, x, zero], dim=-1).reshape(*rotvec.shape[:-1], 3, 3)
    eye = torch.eye(3, dtype=rotvec.dtype, device=rotvec.device).expand_as(k)
    return eye + a[..., None] * k + b[..., None] * (k @ k)


class BodyModel(torch.nn.Module):
    """Torch SMPL-layout body; the model arrays are buffers, so ``.double()`` / ``.to()`` move them."""

    # the buffers registered in __init__ (declared for type checkers: nn.Module's attribute lookup is untyped)
    v_template: torch.Tensor  # (V, 3) m
    shapedirs: torch.Tensor  # (V, 3, S)
    posedirs: torch.Tensor  # (207, V * 3)
    J_regressor: torch.Tensor  # (24, V)
    weights: torch.Tensor  # (V, 24)
    coco_regressor: torch.Tensor  # (17, V)
    faces: torch.Tensor  # (F, 3) int64

    def __init__(self, data: BodyModelData, dtype: torch.dtype = torch.float32) -> None:
        super().__init__()
        self.data = data
        v = data.num_vertices
        self.parents: list[int] = [int(p) for p in data.parents]
        self.register_buffer("v_template", torch.as_tensor(data.v_template, dtype=dtype))
        self.register_buffer("shapedirs", torch.as_tensor(data.shapedirs, dtype=dtype))
        # (207, V*3) so the pose blend is one matmul; empty when the model has none (the blend is then skipped).
        self.use_pose_blend = data.has_pose_blend
        posedirs = data.posedirs.reshape(v * 3, -1).T if self.use_pose_blend else np.zeros((0, v * 3))
        self.register_buffer("posedirs", torch.as_tensor(np.ascontiguousarray(posedirs), dtype=dtype))
        self.register_buffer("J_regressor", torch.as_tensor(data.J_regressor, dtype=dtype))
        self.register_buffer("weights", torch.as_tensor(data.weights, dtype=dtype))
        self.register_buffer("coco_regressor", torch.as_tensor(data.coco_regressor, dtype=dtype))
        self.register_buffer("faces", torch.as_tensor(data.faces.astype(np.int64)), persistent=False)

    @property
    def num_betas(self) -> int:
        return int(self.shapedirs.shape[2])

    def shaped_vertices(self, betas: torch.Tensor) -> torch.Tensor:
        """(B, S') betas -> (B, V, 3) m rest vertices of that shape (first S' components)."""
        s = betas.shape[-1]
        if s > self.num_betas:
            raise ValueError(f"{s} betas given, body model {self.data.name!r} has {self.num_betas} shape components")
        return self.v_template + torch.einsum("bs,vcs->bvc", betas, self.shapedirs[..., :s])

    def rest_joints(self, betas: torch.Tensor) -> torch.Tensor:
        """(B, S') betas -> (B, 24, 3) m joints of that shape in the rest (T) pose."""
        return torch.einsum("jv,bvc->bjc", self.J_regressor, self.shaped_vertices(betas))

    def forward(
        self,
        betas: torch.Tensor,
        global_orient: torch.Tensor,
        body_pose: torch.Tensor,
        transl: torch.Tensor,
    ) -> BodyOutput:
        """betas (B, S'), global_orient (B, 3) rad, body_pose (B, 23, 3) rad, transl (B, 3) m -> BodyOutput.

        betas may also be (1, S') or (S',) and is then shared by all B frames.
        """
        batch = global_orient.shape[0]
        betas = betas.reshape(-1, betas.shape[-1])
        if betas.shape[0] == 1 and batch > 1:
            betas = betas.expand(batch, -1)
        v_shaped = self.shaped_vertices(betas)
        joints_rest = torch.einsum("jv,bvc->bjc", self.J_regressor, v_shaped)
        full_pose = torch.cat([global_orient.reshape(batch, 1, 3), body_pose.reshape(batch, NUM_JOINTS - 1, 3)], 1)
        rot = axis_angle_to_matrix(full_pose)  # (B, 24, 3, 3)
        if self.use_pose_blend:
            eye = torch.eye(3, dtype=rot.dtype, device=rot.device)
            pose_feature = (rot[:, 1:] - eye).reshape(batch, -1)
            v_shaped = v_shaped + (pose_feature @ self.posedirs).reshape(batch, -1, 3)
        joints, skin = self._chain(rot, joints_rest)
        # Linear blend skinning: per-vertex blend of the joints' (rotation, translation).
        blend = torch.einsum("vj,bjxy->bvxy", self.weights, skin)
        vertices = torch.einsum("bvxy,bvy->bvx", blend[..., :3], v_shaped) + blend[..., 3]
        offset = transl.reshape(batch, 1, 3)
        vertices = vertices + offset
        return BodyOutput(
            vertices=vertices,
            joints=joints + offset,
            coco17=torch.einsum("kv,bvc->bkc", self.coco_regressor, vertices),
        )

    def _chain(self, rot: torch.Tensor, joints_rest: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Compose local rotations down the tree.

        Returns posed joints (B, 24, 3) and skinning transforms (B, 24, 3, 4) that map rest-pose points.
        """
        world_rot: list[torch.Tensor] = []
        world_pos: list[torch.Tensor] = []
        for j, parent in enumerate(self.parents):
            if parent < 0:
                world_rot.append(rot[:, j])
                world_pos.append(joints_rest[:, j])
            else:
                bone = joints_rest[:, j] - joints_rest[:, parent]
                world_rot.append(world_rot[parent] @ rot[:, j])
                world_pos.append(world_pos[parent] + (world_rot[parent] @ bone[..., None])[..., 0])
        rot_w = torch.stack(world_rot, 1)
        pos_w = torch.stack(world_pos, 1)
        # x_posed = R_w (x_rest - j_rest) + j_posed
        trans = pos_w - (rot_w @ joints_rest[..., None])[..., 0]
        return pos_w, torch.cat([rot_w, trans[..., None]], dim=-1)


def forward_numpy(
    data: BodyModelData,
    betas: np.ndarray,
    global_orient: np.ndarray,
    body_pose: np.ndarray,
    transl: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """float64 numpy convenience: betas (B, S') or (S',), global_orient (B, 3) rad, body_pose (B, 23, 3) rad,
    transl (B, 3) m -> vertices (B, V, 3), joints (B, 24, 3), coco17 (B, 17, 3), all metres.
    """
    model = BodyModel(data, dtype=torch.float64)
    with torch.no_grad():
        out = model(*(torch.as_tensor(np.asarray(a, dtype=np.float64)) for a in (betas, global_orient, body_pose,
                                                                               transl)))
    return out.vertices.numpy(), out.joints.numpy(), out.coco17.numpy()


def rest_vertices(data: BodyModelData, betas: np.ndarray) -> np.ndarray:
    """(S',) betas -> (V, 3) m vertices of that shape in the rest (T) pose, canonical frame (Y up, facing +Z)."""
    betas = np.asarray(betas, dtype=np.float64).reshape(-1)
    if betas.shape[0] > data.num_betas:
        raise ValueError(f"{betas.shape[0]} betas given, body model {data.name!r} has {data.num_betas} components")
    return data.v_template + data.shapedirs[..., : betas.shape[0]] @ betas


def rest_joints(data: BodyModelData, betas: np.ndarray) -> np.ndarray:
    """(S',) betas -> (24, 3) m joints of that shape in the rest (T) pose, canonical frame (Y up, facing +Z)."""
    return data.J_regressor @ rest_vertices(data, betas)
