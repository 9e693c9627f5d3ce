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

from ringcap.fit.losses import (loss_2d, loss_3d, loss_gmm, loss_reg_pose, loss_reg_shape, loss_smooth,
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
TERMS = ("data_3d", "data_2d", "reg_pose", "reg_shape", "gmm", "vposer", "smooth")  # keys of objective_terms


def objective_terms(body: FitBody, priors: Priors, data: dict[str, torch.Tensor], params: dict[str, torch.Tensor],
                    weights: LossWeights, stage: FitStage, settings: FitSettings, smooth: bool
                    ) -> dict[str, torch.Tensor]:
    """The weighted terms w1 L2D, w2 L3D, w3 Lreg (pose, shape), w4 Lsmooth, w5 LGMM, w6 LVPoser of one window,
    each a scalar, by the names of :data:`TERMS` (a term whose weight is 0 in this stage is left out).

    ``data``/``params`` hold the tensors of :class:`WindowData`/:class:`WindowParams` by field name.
    ``smooth`` False drops L_smooth (windows of frames that are not consecutive, e.g. the shape pass).
    """
    betas, go, bp, tr = params["betas"], params["global_orient"], params["body_pose"], params["transl"]
    p, t = go.shape[:2]
    out = body.model(betas.repeat_interleave(t, dim=0), go.reshape(p * t, 3), bp.reshape(p * t, 23, 3),
                     tr.reshape(p * t, 3))
    coco = out.coco17.reshape(p, t, 17, 3)
    terms = {"data_3d": weights.data_3d * loss_3d(coco, data["target_3d"], data["confidence_3d"])}
    w2d = weights.data_2d * stage.data_2d_scale
    if w2d > 0 and data["projections"].shape[0] > 0:
        terms["data_2d"] = w2d * loss_2d(coco, data["projections"], data["observed_2d"], data["confidence_2d"],
                                         settings.gm_sigma_px, data.get("pixel_scale"))
    prior = stage.prior_scale
    terms["reg_pose"] = prior * weights.reg_pose * loss_reg_pose(bp)
    terms["reg_shape"] = prior * weights.reg_shape * loss_reg_shape(betas)
    if weights.gmm > 0:
        terms["gmm"] = prior * weights.gmm * loss_gmm(priors.gmm, bp)
    if weights.vposer > 0:
        terms["vposer"] = prior * weights.vposer * loss_vposer(priors.vposer, bp)
    w_smooth = weights.smooth * stage.smooth_scale
    if smooth and w_smooth > 0 and t > 1:
        full_pose = torch.cat([go[:, :, None], bp], dim=2)
        vertices = out.vertices[:, : body.n_smooth].reshape(p, t, body.n_smooth, 3)
        terms["smooth"] = w_smooth * loss_smooth(full_pose, vertices, body.vertex_scale)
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
    n_p = params["global_orient"].shape[0]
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
            floor = -float(torch.logsumexp(priors.gmm.log_norm, 0))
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
    return {"global": [params["global_orient"], params["transl"]], "body_pose": [params["body_pose"]],
            "betas": [params["betas"]]}


def fit_window(body: FitBody, priors: Priors, window: WindowData, init: WindowParams, settings: FitSettings,
               *, smooth: bool = True, fit_betas: bool = True) -> WindowParams:
    """Run the settings' stages on one window from ``init``; returns the optimised parameters.

    ``fit_betas`` False holds beta (a stage freeing only beta is then skipped).
    """
    dtype = torch.float64 if settings.double_precision else torch.float32
    as_t = lambda a: torch.as_tensor(np.asarray(a), dtype=dtype)  # noqa: E731
    data = {name: as_t(getattr(window, name)) for name in
            ("target_3d", "confidence_3d", "observed_2d", "confidence_2d", "projections", "pixel_scale")}
    names = ("betas", "global_orient", "body_pose", "transl")
    # The optimiser's variables are the parameters in the preconditioner's units (x = u * scale).
    scale = _scales(body, settings, init.betas.shape[-1], dtype)
    unit = {name: (as_t(getattr(init, name)) / scale[name]).requires_grad_(False) for name in names}
    physical = lambda: {name: unit[name] * scale[name] for name in names}  # noqa: E731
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
    return WindowParams(**result, stage_terms=stage_terms)
