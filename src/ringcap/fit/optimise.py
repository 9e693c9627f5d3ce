"""One window of the fit: the weighted objective and the staged LBFGS over it (all persons and frames batched).

Parameters of a window with P persons and T frames: betas (P, S), global_orient (P, T, 3) rad, body_pose
(P, T, 23, 3) rad, transl (P, T, 3) m. Each stage of the schedule frees some parameter groups and runs
``torch.optim.LBFGS(line_search_fn="strong_wolfe")`` for its iterations; frozen groups keep their values.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field, replace

import numpy as np
import torch
from scipy.spatial.transform import Rotation

from ringcap.body.lbs import axis_angle_to_matrix
from ringcap.fit.losses import (loss_2d, loss_3d, loss_accel, loss_gmm, loss_reg_pose, loss_reg_shape, loss_smooth,
                                loss_vposer)
from ringcap.fit.model import FitBody
from ringcap.fit.priors import Priors
from ringcap.fit.settings import FitSettings, FitStage, LossWeights


@dataclass(frozen=True, eq=False)
class WindowData:
    """Observations of one window, numpy float64.

    target_3d (P, T, 17, 3) m (NaN absent); confidence_3d (P, T, 17); observed_2d (C, P, T, 17, 2) undistorted px
    (NaN absent); confidence_2d (C, P, T, 17); projections (C, 3, 4) ideal-pinhole K [R | t]; pixel_scale
    (C, P, T): reference px per px of that view at that person (see ``FitSettings.reference_px_per_m``).
    """

    target_3d: np.ndarray
    confidence_3d: np.ndarray
    observed_2d: np.ndarray
    confidence_2d: np.ndarray
    projections: np.ndarray
    pixel_scale: np.ndarray


@dataclass(frozen=True, eq=False)
class WindowParams:
    """betas (P, S); global_orient (P, T, 3) rad; body_pose (P, T, 23, 3) rad; transl (P, T, 3) m (numpy).

    stage_terms (from :func:`fit_window`): stage name -> (P, len(TERMS)) each person's weighted loss terms at the
    end of that stage (:data:`TERMS` order; 0 where a term is off).
    """

    betas: np.ndarray
    global_orient: np.ndarray
    body_pose: np.ndarray
    transl: np.ndarray
    stage_terms: dict[str, np.ndarray] = field(default_factory=dict)


VIEW_FIRST = ("observed_2d", "confidence_2d", "pixel_scale")  # WindowData fields indexed (C, P, ...)
TERMS = ("data_3d", "data_2d", "reg_pose", "reg_shape", "gmm", "vposer", "smooth", "accel")  # keys of objective_terms


def objective_terms(body: FitBody, priors: Priors, data: dict[str, torch.Tensor], params: dict[str, torch.Tensor],
                    weights: LossWeights, stage: FitStage, settings: FitSettings, smooth: bool
                    ) -> dict[str, torch.Tensor]:
    """The weighted terms w1 L2D, w2 L3D, w3 Lreg (pose, shape), w4 Lsmooth, w5 LGMM, w6 LVPoser of one window,
    each a scalar, by the names of :data:`TERMS` (a term whose weight is 0 in this stage is left out).

    ``data``/``params`` hold the tensors of :class:`WindowData`/:class:`WindowParams` by field name; the root may
    come as ``root_rotation`` (P, T, 3, 3) matrices instead of ``global_orient`` (what :func:`fit_window` passes).
    ``smooth`` False drops L_smooth and L_accel (windows of frames that are not consecutive, e.g. the shape pass).
    """
    betas, bp, tr = params["betas"], params["body_pose"], params["transl"]
    p, t = bp.shape[:2]
    root = params["root_rotation"] if "root_rotation" in params else axis_angle_to_matrix(params["global_orient"])
    # The body posed with the root at rest, then turned about its rest pelvis (which no body pose moves) and
    # translated: the model's own result, with the root as a matrix.
    out = body.model(betas.repeat_interleave(t, dim=0), torch.zeros_like(tr.reshape(p * t, 3)),
                     bp.reshape(p * t, 23, 3), torch.zeros_like(tr.reshape(p * t, 3)))
    pelvis = out.joints[:, :1].reshape(p, t, 1, 3)
    place = lambda x: pelvis + (x.reshape(p, t, -1, 3) - pelvis) @ root.transpose(-1, -2) + tr[:, :, None]  # noqa: E731
    coco = place(out.coco17)
    terms = {"data_3d": weights.data_3d * loss_3d(coco, data["target_3d"], data["confidence_3d"])}
    w2d = weights.data_2d * stage.data_2d_scale
    if w2d > 0 and data["projections"].shape[0] > 0:
        terms["data_2d"] = w2d * loss_2d(coco, data["projections"], data["observed_2d"], data["confidence_2d"],
                                         settings.gm_sigma_px, data.get("pixel_scale"))
    prior = stage.prior_scale
    terms["reg_pose"] = prior * weights.reg_pose * loss_reg_pose(bp)
    terms["reg_shape"] = prior * weights.reg_shape * loss_reg_shape(betas)
    if weights.gmm > 0:
        terms["gmm"] = prior * weights.gmm * loss_gmm(priors.gmm, bp, settings.gmm_saturation_nats)
    if weights.vposer > 0:
        terms["vposer"] = prior * weights.vposer * loss_vposer(priors.vposer, bp, settings.vposer_saturation)
    w_smooth, w_accel = weights.smooth * stage.smooth_scale, weights.accel * stage.smooth_scale
    if smooth and (w_smooth > 0 and t > 1 or w_accel > 0 and t > 2):
        vertices = place(out.vertices[:, : body.n_smooth])
        if w_smooth > 0:
            terms["smooth"] = w_smooth * loss_smooth(bp, vertices, body.vertex_scale, root_rotation=root)
        if w_accel > 0 and t > 2:
            terms["accel"] = w_accel * loss_accel(vertices, body.vertex_scale)
    return terms


def objective(body: FitBody, priors: Priors, data: dict[str, torch.Tensor], params: dict[str, torch.Tensor],
              weights: LossWeights, stage: FitStage, settings: FitSettings, smooth: bool) -> torch.Tensor:
    """The weighted sum w1 L2D + w2 L3D + w3 Lreg + w4 Lsmooth + w5 LGMM + w6 LVPoser of one window (a scalar):
    the sum of :func:`objective_terms`."""
    terms = objective_terms(body, priors, data, params, weights, stage, settings, smooth)
    return torch.stack(list(terms.values())).sum()


def _person_terms(body: FitBody, priors: Priors, data: dict[str, torch.Tensor], params: dict[str, torch.Tensor],
                  weights: LossWeights, stage: FitStage, settings: FitSettings, smooth: bool) -> np.ndarray:
    """(P, len(TERMS)) each person's weighted terms at the current parameters (0 where a term is off), no grad;
    the GMM term counted above the mixture's lowest possible value.

    The data and prior terms are sums over persons, so a person's terms are those of the window cut to him."""
    n_p = params["body_pose"].shape[0]
    out = np.zeros((n_p, len(TERMS)))
    with torch.no_grad():
        for i in range(n_p):
            sl = slice(i, i + 1)
            d = {k: (v[:, sl] if k in VIEW_FIRST else v if k == "projections" else v[sl])
                 for k, v in data.items()}
            terms = objective_terms(body, priors, d, {k: v[sl] for k, v in params.items()}, weights, stage,
                                    settings, smooth)
            for name, value in terms.items():
                out[i, TERMS.index(name)] = float(value)
        if weights.gmm > 0:
            # A mixture's negative log-likelihood can be negative: count it above its floor, -log sum_k of the
            # components' peak densities, so that every term is >= 0 and shares are meaningful.
            floor = float(priors.gmm.nll_floor())
            out[:, TERMS.index("gmm")] -= stage.prior_scale * weights.gmm * floor
    return out


def _scales(body: FitBody, settings: FitSettings, n_betas: int, dtype: torch.dtype) -> dict[str, torch.Tensor]:
    """Per-parameter units of the optimiser (broadcasting against each parameter); all 1 without
    preconditioning."""
    ones = {"betas": torch.ones(n_betas, dtype=dtype), "global_orient": torch.ones(1, dtype=dtype),
            "body_pose": torch.ones(23, 1, dtype=dtype), "transl": torch.ones(1, dtype=dtype)}
    if not settings.precondition or body.scales is None:
        return ones
    s = body.scales
    return {"betas": torch.as_tensor(s.betas[:n_betas], dtype=dtype),
            "global_orient": torch.full((1,), s.orient, dtype=dtype),
            "body_pose": torch.as_tensor(s.body_pose, dtype=dtype)[:, None],
            "transl": torch.full((1,), s.transl, dtype=dtype)}


def _groups(params: dict[str, torch.Tensor]) -> dict[str, list[torch.Tensor]]:
    return {"global": [params["root_turn"], params["pelvis_shift"]], "body_pose": [params["body_pose"]],
            "betas": [params["betas"]]}


def nearest_representative(rotvec: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """(..., 3) axis-angle -> the same rotations, each as the vector (angle or angle - 2 pi about its axis) nearer
    ``reference`` (..., 3), so that the fitted root stays continuous with its start."""
    theta = np.linalg.norm(rotvec, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        alt = np.where(theta > 1e-9, rotvec * (1.0 - 2.0 * np.pi / theta), rotvec)
    nearer = np.linalg.norm(alt - reference, axis=-1) < np.linalg.norm(rotvec - reference, axis=-1)
    return np.where(nearer[..., None], alt, rotvec)


def fit_window(body: FitBody, priors: Priors, window: WindowData, init: WindowParams, settings: FitSettings,
               *, smooth: bool = True, fit_betas: bool = True) -> WindowParams:
    """Run the settings' stages on one window from ``init``; returns the optimised parameters.

    ``fit_betas`` False holds beta (a stage freeing only beta is then skipped).
    """
    dtype = torch.float64 if settings.double_precision else torch.float32
    as_t = lambda a: torch.as_tensor(np.asarray(a), dtype=dtype)  # noqa: E731
    data = {name: as_t(getattr(window, name)) for name in
            ("target_3d", "confidence_3d", "observed_2d", "confidence_2d", "projections", "pixel_scale")}
    # The optimiser's variables are the parameters in the preconditioner's units (x = u * scale). The root is
    # optimised in the body's own axes at its start: it turns from the start (R = R_start exp(turn)) and its
    # pelvis moves from the start by R_start shift (SMPL's translation is the pelvis' world position less its
    # rest position, which beta moves). Every variable is then the same number whatever world frame the
    # calibration uses, and so is every gradient: LBFGS takes the same steps (torch's LBFGS sizes its first step
    # by the gradient's L1 norm, which a rotated world gradient changes) and the fit moves with the world.
    scale = _scales(body, settings, init.betas.shape[-1], dtype)
    rest_pelvis = lambda betas: body.model.rest_joints(betas)[:, None, 0]  # noqa: E731  (P, 1, 3) m
    unit = {name: (as_t(getattr(init, name)) / scale[name]).requires_grad_(False) for name in ("betas", "body_pose")}
    root_start = axis_angle_to_matrix(as_t(init.global_orient))  # (P, T, 3, 3)
    with torch.no_grad():
        pelvis_start = as_t(init.transl) + rest_pelvis(as_t(init.betas))  # (P, T, 3) m
    unit["root_turn"] = torch.zeros(init.global_orient.shape, dtype=dtype)
    unit["pelvis_shift"] = torch.zeros(init.transl.shape, dtype=dtype)

    def physical() -> dict[str, torch.Tensor]:
        betas = unit["betas"] * scale["betas"]
        shift = (root_start @ (unit["pelvis_shift"] * scale["transl"])[..., None])[..., 0]
        return {"betas": betas, "body_pose": unit["body_pose"] * scale["body_pose"],
                "transl": pelvis_start + shift - rest_pelvis(betas),
                "root_rotation": root_start @ axis_angle_to_matrix(unit["root_turn"] * scale["global_orient"])}
    vposer = priors.vposer
    if next(vposer.parameters()).dtype != dtype:  # a copy: the caller's module keeps its dtype
        vposer = copy.deepcopy(vposer).to(dtype)
    priors_t = replace(priors, vposer=vposer)
    groups = _groups(unit)
    stage_terms: dict[str, np.ndarray] = {}
    for stage in settings.stages:
        free = [g for g in stage.free if fit_betas or g != "betas"]
        if not free:
            continue
        tensors = [x for g in free for x in groups[g]]
        for name, x in unit.items():
            x.requires_grad_(any(x is y for y in tensors))
        optimiser = torch.optim.LBFGS(tensors, lr=1.0, max_iter=stage.iterations,
                                      history_size=settings.lbfgs_history, line_search_fn="strong_wolfe",
                                      tolerance_grad=1e-9, tolerance_change=1e-12)

        def closure() -> torch.Tensor:
            optimiser.zero_grad()
            loss = objective(body, priors_t, data, physical(), settings.weights, stage, settings, smooth)
            loss.backward()
            return loss

        optimiser.step(closure)
        stage_terms[stage.name] = _person_terms(body, priors_t, data, physical(), settings.weights, stage,
                                                settings, smooth)
    with torch.no_grad():
        result = {name: x.detach().numpy().astype(np.float64) for name, x in physical().items()}
    root = result.pop("root_rotation")
    rotvec = Rotation.from_matrix(root.reshape(-1, 3, 3)).as_rotvec().reshape(root.shape[:-1])
    result["global_orient"] = nearest_representative(rotvec, np.asarray(init.global_orient, dtype=np.float64))
    return WindowParams(**result, stage_terms=stage_terms)
