"""The terms of the poster's kinematic objective, each a small pure torch function of batched tensors.

Shapes use P persons and T frames of one window. Every data term is a sum over persons of a *mean over frames*
(the poster's sums over frames divided by T, as its prior terms are), so the balance between terms does not depend
on the window length: the minimiser is the poster's with w1, w2, w4 scaled by 1/T. Missing observations carry zero
confidence (their values may be NaN; they never reach a gradient).
"""

from __future__ import annotations

import torch

from ringcap.fit.priors import GaussianMixturePrior, VPoser


def geman_mcclure(squared_residual: torch.Tensor, sigma: float) -> torch.Tensor:
    """Geman-McClure rho of a squared residual: (...) r^2 -> (...) sigma^2 r^2 / (sigma^2 + r^2), r's unit squared."""
    s2 = sigma * sigma
    return s2 * squared_residual / (s2 + squared_residual)


def project(points: torch.Tensor, projections: torch.Tensor) -> torch.Tensor:
    """Pinhole projection: points (..., 3) m, projections (C, 3, 4) (K [R | t]) -> (C, ..., 2) ideal-pinhole px."""
    flat = points.reshape(-1, 3)
    homo = torch.einsum("cij,nj->cni", projections[..., :3], flat) + projections[:, None, :, 3]
    # The windows start from triangulated joints in front of every camera; the clamp only guards the line search.
    depth = homo[..., 2:].clamp(min=1e-3)
    return (homo[..., :2] / depth).reshape(projections.shape[0], *points.shape[:-1], 2)


def loss_2d(joints: torch.Tensor, projections: torch.Tensor, observed_px: torch.Tensor, confidence: torch.Tensor,
            sigma_px: float, pixel_scale: torch.Tensor | None = None) -> torch.Tensor:
    """L2D = sum_views sum_joints c rho(s (J_proj - J_2D)).

    joints (P, T, J, 3) m; projections (C, 3, 4); observed_px (C, P, T, J, 2) undistorted px (NaN where absent);
    confidence (C, P, T, J) (0 where absent); pixel_scale s (C, P, T) (None: 1), the factor taking a view's px
    to the reference px in which sigma_px and the weight are given -> scalar px^2 (sum over persons of the mean
    over frames).
    """
    residual = project(joints, projections) - torch.nan_to_num(observed_px)
    if pixel_scale is not None:
        residual = residual * pixel_scale[..., None, None]
    rho = geman_mcclure((residual * residual).sum(-1), sigma_px)
    return (confidence * rho).sum() / joints.shape[1]


def loss_3d(joints: torch.Tensor, target: torch.Tensor, confidence: torch.Tensor) -> torch.Tensor:
    """L3D = sum_i c_i ||J_i - J_3D,i||^2: joints, target (P, T, J, 3) m (target NaN where absent), confidence
    (P, T, J) -> scalar m^2 (sum over persons of the mean over frames)."""
    diff = joints - torch.nan_to_num(target)
    return (confidence * (diff * diff).sum(-1)).sum() / joints.shape[1]


def loss_reg_pose(body_pose: torch.Tensor) -> torch.Tensor:
    """||theta_body||^2: body_pose (P, T, 23, 3) rad -> scalar rad^2 (sum over persons of the mean over frames)."""
    return (body_pose * body_pose).sum() / body_pose.shape[1]


def loss_reg_shape(betas: torch.Tensor) -> torch.Tensor:
    """||beta||^2: betas (P, S) -> scalar (sum over persons)."""
    return (betas * betas).sum()


def loss_smooth(full_pose: torch.Tensor, vertices: torch.Tensor, vertex_scale: float = 1.0,
                root_rotation: torch.Tensor | None = None) -> torch.Tensor:
    """L_smooth = sum_t ||theta^t - theta^(t-1)||^2 + ||M^t - M^(t-1)||^2.

    full_pose (P, T, J, 3) rad (global_orient and body pose, J = 24; or the body pose alone, J = 23, with
    ``root_rotation``); vertices (P, T, V', 3) m, a subset of the mesh whose summed squared displacement is
    multiplied by ``vertex_scale`` (V / V' to stand for the whole mesh); root_rotation (P, T, 3, 3) the root's
    rotation matrices, whose change counts as 1/2 ||R^t - R^(t-1)||_F^2 = 2 (1 - cos angle) ~ angle^2: the same
    for small steps as the axis-angle difference, but the same whatever world frame the root turns in (the
    difference of two world axis-angle vectors is not) -> scalar (sum over persons of the sum over frame pairs
    divided by T).
    """
    d_pose = full_pose[:, 1:] - full_pose[:, :-1]
    d_vert = vertices[:, 1:] - vertices[:, :-1]
    total = (d_pose * d_pose).sum() + vertex_scale * (d_vert * d_vert).sum()
    if root_rotation is not None:
        d_root = root_rotation[:, 1:] - root_rotation[:, :-1]
        total = total + 0.5 * (d_root * d_root).sum()
    return total / full_pose.shape[1]


def loss_accel(vertices: torch.Tensor, vertex_scale: float = 1.0) -> torch.Tensor:
    """L_accel = sum_t ||M^(t+1) - 2 M^t + M^(t-1)||^2, the squared second difference over time of the placed
    mesh points (root turn and translation included): zero for motion at constant velocity, so unlike L_smooth it
    does not slow the body down, only the changes of its velocity (the accelerations physics must explain by force).

    vertices (P, T, V', 3) m, a subset of the mesh whose summed squared second difference is multiplied by
    ``vertex_scale`` (V / V' to stand for the whole mesh) -> scalar m^2 (sum over persons of the sum over frame
    triples divided by T; 0 when T < 3).
    """
    d2 = vertices[:, 2:] - 2 * vertices[:, 1:-1] + vertices[:, :-2]
    return vertex_scale * (d2 * d2).sum() / vertices.shape[1]


def saturate(value: torch.Tensor, scale: float | None) -> torch.Tensor:
    """Geman-McClure saturation of a non-negative penalty: (...) x -> c x / (c + x) with c = ``scale`` (None: x).

    Equal to x to first order where x << c, bounded by c: a prior evaluated through it still shapes the poses it
    knows but stops pulling, with a gradient falling as (c / (c + x))^2, a pose far outside what it was trained on,
    which the evidence then decides."""
    return value if scale is None else scale * value / (scale + value)


def loss_gmm(prior: GaussianMixturePrior, body_pose: torch.Tensor, saturation_nats: float | None = None
             ) -> torch.Tensor:
    """L_GMM = 1/N sum_i GMM(theta_i): body_pose (P, T, 23, 3) rad -> scalar nats (sum over persons of the mean
    over frames of the mixture's negative log-likelihood). With ``saturation_nats`` each frame's likelihood above
    the mixture's floor (:meth:`~ringcap.fit.priors.GaussianMixturePrior.nll_floor`, so that it is >= 0) passes through
    :func:`saturate` first (the floor added back: the same value as without it near the mixture's modes)."""
    p, t = body_pose.shape[:2]
    nll = prior.negative_log_likelihood(body_pose.reshape(p * t, -1))
    if saturation_nats is not None:
        floor = prior.nll_floor().to(nll.dtype)
        nll = floor + saturate(nll - floor, saturation_nats)
    return nll.sum() / t


def loss_vposer(vposer: VPoser, body_pose: torch.Tensor, saturation: float | None = None) -> torch.Tensor:
    """L_VPoser = 1/N sum_i ||z(theta_i)||^2: body_pose (P, T, 23, 3) rad (VPoser reads joints 1..21) -> scalar
    (sum over persons of the mean over frames; z is the encoder's mean), each frame's ||z||^2 through
    :func:`saturate` with ``saturation``."""
    p, t = body_pose.shape[:2]
    z = vposer.encode_mean(body_pose[:, :, : vposer.num_joints].reshape(p * t, -1))
    return saturate((z * z).sum(-1), saturation).sum() / t
