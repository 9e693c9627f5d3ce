"""ringcap.fit: loss terms, priors and their file layouts, the reduced body, the staged LBFGS fit, its table."""

from __future__ import annotations

import copy
import pickle
from dataclasses import replace

import numpy as np
import pyarrow as pa
import pytest
import torch
from scipy.spatial.transform import Rotation
from scipy.stats import multivariate_normal

from ringcap.associate.result import Association
from ringcap.body import BodyModel, forward_numpy, load_body_model, world_global_orient
from ringcap.errors import ConfigError
from ringcap.fit import (FitSettings, FitStage, GaussianMixturePrior, LossWeights, SMPLFit, VPoser, fit_bout,
                         fit_metrics, load_gmm, load_priors, load_vposer)
from ringcap.fit.losses import (geman_mcclure, loss_2d, loss_3d, loss_accel, loss_gmm, loss_reg_pose, loss_reg_shape,
                                loss_smooth, loss_vposer, project)
from ringcap.fit.diagnostics import NOISE_FLOOR_MM
from ringcap.fit.model import continuous_rotvec, initial_root, reduced_body
from ringcap.fit.stage import windows
from ringcap.io import ground_truth as gt
from ringcap.io.keypoints2d import Keypoints2D
from ringcap.settings import parse_settings
from ringcap.synth.bodies import make_boxers
from ringcap.synth.motion import generate_motion
from ringcap.synth.rig import ring_rig
from ringcap.triangulate.stage import Joints3D, Source

torch.set_num_threads(1)
RNG = np.random.default_rng(0)


@pytest.fixture(scope="module")
def body():
    return load_body_model()


@pytest.fixture(scope="module")
def priors():
    return load_priors()


def _perturbations(x: torch.Tensor, n: int = 5, scale: float = 0.05) -> list[torch.Tensor]:
    g = torch.Generator().manual_seed(1)
    return [x + scale * torch.randn(x.shape, generator=g, dtype=x.dtype) for _ in range(n)]


# ---- losses: minimum at the truth ----

def test_data_terms_are_zero_at_the_truth_and_grow_away_from_it():
    rig = ring_rig(3, 640, 480, 0, distortion=False)
    joints = torch.as_tensor(RNG.normal([0, 0, 1.2], 0.3, size=(2, 4, 17, 3)))
    P = torch.as_tensor(rig.projection_matrices())
    obs = project(joints, P)
    np.testing.assert_allclose(obs.numpy(), rig.project(joints.numpy(), distort=False), atol=1e-9)
    c2, c3 = torch.rand(3, 2, 4, 17, dtype=torch.float64), torch.rand(2, 4, 17, dtype=torch.float64)
    assert loss_2d(joints, P, obs, c2, 20.0) == 0 and loss_3d(joints, joints, c3) == 0
    for moved in _perturbations(joints):
        assert loss_2d(moved, P, obs, c2, 20.0) > 0 and loss_3d(moved, joints, c3) > 0
    # Missing observations (NaN, zero confidence) contribute nothing, not NaN.
    obs_missing, c_missing = obs.clone(), c2.clone()
    obs_missing[0, 0, 0, 0] = float("nan")
    c_missing[0, 0, 0, 0] = 0
    assert torch.isfinite(loss_2d(joints, P, obs_missing, c_missing, 20.0))


def test_geman_mcclure_is_robust():
    r2 = torch.tensor([0.0, 1.0, 100.0, 1e6], dtype=torch.float64)
    rho = geman_mcclure(r2, 10.0)
    assert rho[0] == 0 and torch.all(rho[1:] > 0) and torch.all(torch.diff(rho) > 0)
    assert rho[-1] < 100.0  # bounded by sigma^2: an outlier costs no more than sigma^2
    assert abs(rho[1] - 1.0) < 0.02  # quadratic near zero


def test_regularisers_and_smoothness_are_minimal_at_rest_and_constant_motion():
    pose = torch.zeros(1, 5, 23, 3, dtype=torch.float64)
    betas = torch.zeros(1, 10, dtype=torch.float64)
    assert loss_reg_pose(pose) == 0 and loss_reg_shape(betas) == 0
    assert all(loss_reg_pose(p) > 0 for p in _perturbations(pose))
    still_pose = torch.as_tensor(RNG.normal(size=(1, 1, 24, 3))).repeat(1, 6, 1, 1)
    still_verts = torch.as_tensor(RNG.normal(size=(1, 1, 30, 3))).repeat(1, 6, 1, 1)
    assert loss_smooth(still_pose, still_verts, 3.0) == 0
    assert all(loss_smooth(p, still_verts, 3.0) > 0 for p in _perturbations(still_pose))
    assert all(loss_smooth(still_pose, v, 3.0) > 0 for v in _perturbations(still_verts))
    # The vertex sum is scaled: twice the scale, twice the vertex part.
    moved = _perturbations(still_verts)[0]
    assert torch.isclose(loss_smooth(still_pose, moved, 2.0), 2 * loss_smooth(still_pose, moved, 1.0))


def test_acceleration_term_is_zero_at_constant_velocity_and_positive_otherwise():
    start = torch.as_tensor(RNG.normal(size=(2, 1, 30, 3)))
    velocity = torch.as_tensor(RNG.normal(0, 0.05, size=(2, 1, 30, 3)))
    steady = start + velocity * torch.arange(7, dtype=torch.float64)[None, :, None, None]
    assert loss_accel(steady, 3.0).item() < 1e-24
    assert all(loss_accel(v, 3.0) > 0 for v in _perturbations(steady))
    # Unlike L_smooth, it does not charge the velocity itself; it charges a change of velocity by its square.
    pose = torch.zeros(2, 7, 24, 3, dtype=torch.float64)
    assert loss_smooth(pose, steady, 3.0) > 0
    kick = steady.clone()
    kick[:, 3] += 0.01
    # One displaced frame t: second differences -2d at t, +d at t-1 and t+1 -> (1 + 4 + 1) d^2 per coordinate.
    expected = 3.0 * 6 * 0.01**2 * 2 * 30 * 3 / 7
    assert loss_accel(kick, 3.0).item() == pytest.approx(expected, rel=1e-9)
    assert loss_accel(kick[:, :2], 3.0) == 0  # fewer than three frames: no second difference


def test_acceleration_term_makes_a_tiny_fit_minimal_at_the_truth():
    """A noisy sequence fitted by L3D + w L_accel: the truth (constant velocity) is the minimiser's limit, and the
    weighted fit is closer to it than the data alone; a weight that also charges the truth's steps (L_smooth) is
    not."""
    t, j = 40, 4
    times = torch.arange(t, dtype=torch.float64)[None, :, None, None]
    truth = torch.as_tensor(RNG.normal(size=(1, 1, j, 3))) + 0.03 * times * torch.tensor([1.0, -0.5, 0.2],
                                                                                          dtype=torch.float64)
    noisy = truth + torch.as_tensor(RNG.normal(0, 0.02, size=truth.shape))
    conf = torch.ones(1, t, j, dtype=torch.float64)

    def fitted(w_accel: float, w_smooth: float = 0.0) -> torch.Tensor:
        x = noisy.clone().requires_grad_(True)
        opt = torch.optim.LBFGS([x], max_iter=500, tolerance_grad=1e-12, tolerance_change=1e-15,
                                line_search_fn="strong_wolfe")

        def closure() -> torch.Tensor:
            opt.zero_grad()
            loss = (loss_3d(x, noisy, conf) + w_accel * loss_accel(x)
                    + w_smooth * loss_smooth(torch.zeros(1, t, 24, 3, dtype=torch.float64), x))
            loss.backward()
            return loss

        opt.step(closure)
        return x.detach()

    def error(x: torch.Tensor) -> float:
        return float((x - truth).norm(dim=-1).mean())

    assert loss_accel(truth).item() < 1e-24 < loss_accel(noisy).item()
    errors = [error(fitted(w)) for w in (0.0, 1.0, 100.0, 1e5)]
    assert errors[0] == pytest.approx(error(noisy), rel=1e-6)
    assert errors[0] > errors[1] > errors[2] > errors[3]
    assert errors[3] < 0.5 * errors[0]
    # First differences pull a moving truth toward standing still: a strong L_smooth ends far from it.
    assert error(fitted(0.0, 1e5)) > errors[0]


def test_acceleration_weight_follows_the_frame_rate_and_the_stage_scale(body, priors):
    from ringcap.fit.optimise import objective_terms

    settings = FitSettings(weights=LossWeights(smooth=2.0, accel=3.0))
    at_60 = settings.at_frame_rate((60.0 / 30.0) ** 2)
    assert at_60.weights.smooth == pytest.approx(8.0) and at_60.weights.accel == pytest.approx(48.0)
    # The same motion sampled twice as fast has second differences a quarter as large: the same cost.
    accelerating = torch.as_tensor(RNG.normal(size=(1, 1, 5, 3))) + 0.5 * torch.arange(
        7, dtype=torch.float64)[None, :, None, None] ** 2 / 30.0**2
    fast = torch.as_tensor(accelerating.numpy()[:, :1]) + 0.5 * torch.arange(
        13, dtype=torch.float64)[None, :, None, None] ** 2 / 60.0**2
    cost_30 = settings.weights.accel * loss_accel(accelerating) * accelerating.shape[1] / (accelerating.shape[1] - 2)
    cost_60 = at_60.weights.accel * loss_accel(fast) * fast.shape[1] / (fast.shape[1] - 2)
    assert float(cost_60) == pytest.approx(float(cost_30), rel=1e-9)
    # In the objective, w_accel is scaled by the stage's smooth_scale and dropped where smoothness is off.
    fit_body = reduced_body(body, 16, torch.float64)
    g = torch.Generator().manual_seed(0)
    p, t = 1, 5
    params = {"betas": torch.zeros(p, 10, dtype=torch.float64),
              "global_orient": torch.randn(p, t, 3, generator=g, dtype=torch.float64) * 0.3,
              "body_pose": torch.randn(p, t, 23, 3, generator=g, dtype=torch.float64) * 0.2,
              "transl": torch.randn(p, t, 3, generator=g, dtype=torch.float64) * 0.1}
    data = {"target_3d": torch.zeros(p, t, 17, 3, dtype=torch.float64),
            "confidence_3d": torch.ones(p, t, 17, dtype=torch.float64),
            "observed_2d": torch.zeros(0, p, t, 17, 2, dtype=torch.float64),
            "confidence_2d": torch.zeros(0, p, t, 17, dtype=torch.float64),
            "projections": torch.zeros(0, 3, 4, dtype=torch.float64)}
    pr = replace(priors, vposer=copy.deepcopy(priors.vposer).double())  # .double() converts the shared fixture
    stage = FitStage("s", ("global", "body_pose"), 1, smooth_scale=1.0)
    base = objective_terms(fit_body, pr, data, params, settings.weights, stage, settings, True)["accel"]
    half = objective_terms(fit_body, pr, data, params, settings.weights, replace(stage, smooth_scale=0.5), settings,
                           True)["accel"]
    assert float(base) > 0 and float(half) == pytest.approx(0.5 * float(base), rel=1e-12)
    assert "accel" not in objective_terms(fit_body, pr, data, params, settings.weights, stage, settings, False)


def test_gmm_term_is_minimal_at_the_mean_of_a_single_gaussian():
    d = 69
    a = RNG.normal(size=(d, d))
    cov = a @ a.T / d + 0.1 * np.eye(d)
    mean = RNG.normal(0, 0.2, size=d)
    prior = GaussianMixturePrior(mean[None], cov[None], np.ones(1))
    truth = torch.as_tensor(mean.reshape(1, 1, 23, 3))
    at_truth = loss_gmm(prior, truth)
    assert all(loss_gmm(prior, p) > at_truth for p in _perturbations(truth))
    np.testing.assert_allclose(at_truth.item(), -multivariate_normal(mean, cov).logpdf(mean), rtol=1e-9)


def test_vposer_term_is_minimal_where_the_latent_is_zero():
    torch.manual_seed(0)
    vposer = VPoser(16, 4).double().eval()
    truth = torch.as_tensor(RNG.normal(0, 0.3, size=(1, 1, 23, 3)))
    with torch.no_grad():  # shift the latent head so that z(truth) = 0
        vposer.encoder_net[8].mu.bias -= vposer.encode_mean(truth[0, :, :21].reshape(1, 63))[0]
    assert loss_vposer(vposer, truth).item() < 1e-20
    assert all(loss_vposer(vposer, p) > 1e-6 for p in _perturbations(truth))


def test_saturated_priors_shape_the_poses_they_know_and_let_go_of_the_others():
    from ringcap.fit.losses import saturate

    x = torch.tensor([0.0, 1.0, 100.0, 1e6], dtype=torch.float64)
    assert torch.equal(saturate(x, None), x)
    sat = saturate(x, 100.0)
    assert sat[0] == 0.0 and sat[1] == pytest.approx(1.0, rel=0.011) and sat[2] == pytest.approx(50.0)
    assert sat[3] < 100.0  # bounded by the scale
    d = 69
    mean = RNG.normal(0, 0.2, size=d)
    prior = GaussianMixturePrior(mean[None], np.eye(d)[None] * 0.01, np.ones(1))
    floor = -float(torch.logsumexp(prior.log_norm, 0))
    at_mode = torch.as_tensor(mean.reshape(1, 1, 23, 3))
    # at the mode the likelihood is the floor: the saturated term is the plain one
    assert loss_gmm(prior, at_mode, 50.0).item() == pytest.approx(loss_gmm(prior, at_mode).item(), abs=1e-9)
    assert loss_gmm(prior, at_mode).item() == pytest.approx(floor, abs=1e-9)
    far = (at_mode + 2.0).requires_grad_(True)  # 2 rad off every axis: ~4e4 nats above the floor
    plain = loss_gmm(prior, far)
    capped = loss_gmm(prior, far, 50.0)
    assert plain.item() - floor > 1e4 and capped.item() - floor < 50.0
    g_plain = torch.autograd.grad(plain, far)[0].norm()
    g_capped = torch.autograd.grad(capped, far)[0].norm()
    excess = plain.item() - floor
    assert (g_capped / g_plain).item() == pytest.approx((50.0 / (50.0 + excess)) ** 2, rel=1e-6)
    near = (at_mode + 0.01).requires_grad_(True)  # barely off the mode: nearly the plain pull
    ratio = (torch.autograd.grad(loss_gmm(prior, near, 50.0), near)[0].norm()
             / torch.autograd.grad(loss_gmm(prior, near), near)[0].norm())
    assert 0.95 < ratio.item() <= 1.0
    torch.manual_seed(0)
    vposer = VPoser(16, 4).double().eval()
    pose = torch.as_tensor(RNG.normal(0, 3.0, size=(1, 2, 23, 3)))
    assert loss_vposer(vposer, pose, 0.1).item() < 0.1 < loss_vposer(vposer, pose).item()  # a mean of frames < 0.1
    with pytest.raises(ConfigError, match="gmm_saturation_nats"):
        FitSettings(gmm_saturation_nats=0.0)


# ---- losses: gradients ----

def test_loss_gradients_pass_gradcheck_in_float64():
    rig = ring_rig(2, 640, 480, 0, distortion=False)
    P = torch.as_tensor(rig.projection_matrices())
    joints = torch.as_tensor(RNG.normal([0, 0, 1.2], 0.3, size=(1, 2, 3, 3)), dtype=torch.float64)
    obs = project(joints, P).detach() + torch.as_tensor(RNG.normal(0, 15, size=(2, 1, 2, 3, 2)))
    c2 = torch.rand(2, 1, 2, 3, dtype=torch.float64)
    target = joints.detach() + 0.05
    c3 = torch.rand(1, 2, 3, dtype=torch.float64)
    x = joints.clone().requires_grad_(True)
    assert torch.autograd.gradcheck(lambda j: loss_2d(j, P, obs, c2, 20.0), (x,))
    assert torch.autograd.gradcheck(lambda j: loss_3d(j, target, c3), (x,))
    pose = torch.as_tensor(RNG.normal(0, 0.2, size=(1, 3, 24, 3))).requires_grad_(True)
    verts = torch.as_tensor(RNG.normal(size=(1, 3, 5, 3))).requires_grad_(True)
    assert torch.autograd.gradcheck(lambda p, v: loss_smooth(p, v, 2.5), (pose, verts))
    assert torch.autograd.gradcheck(lambda v: loss_accel(v, 2.5), (verts,))
    body_pose = torch.as_tensor(RNG.normal(0, 0.2, size=(1, 2, 23, 3))).requires_grad_(True)
    a = RNG.normal(size=(2, 69, 69))
    gmm = GaussianMixturePrior(RNG.normal(0, 0.2, size=(2, 69)), a @ a.transpose(0, 2, 1) / 69 + 0.1 * np.eye(69),
                               np.array([0.3, 0.7]))
    assert torch.autograd.gradcheck(lambda p: loss_gmm(gmm, p), (body_pose,))
    assert torch.autograd.gradcheck(lambda p: loss_gmm(gmm, p, 30.0), (body_pose,))
    torch.manual_seed(0)
    vposer = VPoser(8, 4).double().eval()
    assert torch.autograd.gradcheck(lambda p: loss_vposer(vposer, p), (body_pose,))
    assert torch.autograd.gradcheck(lambda p: loss_vposer(vposer, p, 5.0), (body_pose,))
    assert torch.autograd.gradcheck(lambda p: loss_reg_pose(p), (body_pose,))


def test_3d_loss_through_the_body_model_passes_gradcheck(body):
    fit_body = reduced_body(body, 16, torch.float64)
    target = torch.as_tensor(forward_numpy(body, np.zeros(10), world_global_orient(0.3)[None],
                                           RNG.normal(0, 0.2, (1, 23, 3)), np.zeros((1, 3)))[2][None])
    conf = torch.ones(1, 1, 17, dtype=torch.float64)
    betas = torch.zeros(1, 10, dtype=torch.float64, requires_grad=True)
    pose = torch.as_tensor(RNG.normal(0, 0.2, (1, 23, 3))).requires_grad_(True)
    go = torch.as_tensor(world_global_orient(0.2)[None]).requires_grad_(True)

    def loss(b: torch.Tensor, g: torch.Tensor, p: torch.Tensor) -> torch.Tensor:
        out = fit_body.model(b, g, p, torch.zeros(1, 3, dtype=torch.float64))
        return loss_3d(out.coco17[None], target, conf)

    assert torch.autograd.gradcheck(loss, (betas, go, pose))


# ---- the reduced body ----

def test_reduced_body_equals_the_full_model(body):
    fit_body = reduced_body(body, 64, torch.float64)
    full = BodyModel(body, dtype=torch.float64)
    args = [torch.as_tensor(a) for a in (RNG.normal(0, 1, (3, 10)), RNG.normal(0, 0.5, (3, 3)),
                                         RNG.normal(0, 0.4, (3, 23, 3)), RNG.normal(0, 1, (3, 3)))]
    a, b = full(*args), fit_body.model(*args)
    assert torch.allclose(a.joints, b.joints, atol=1e-9)
    assert torch.allclose(a.coco17, b.coco17, atol=1e-6)
    idx = np.unique(np.linspace(0, body.num_vertices - 1, 64).round().astype(int))
    assert torch.allclose(a.vertices[:, idx], b.vertices[:, : fit_body.n_smooth], atol=1e-9)
    assert fit_body.vertex_scale == pytest.approx(body.num_vertices / fit_body.n_smooth)
    assert b.vertices.shape[1] < body.num_vertices / 10


def test_initial_root_recovers_orientation_and_translation(body):
    betas = RNG.normal(0, 0.5, 10)
    go = np.stack([world_global_orient(y) for y in (0.0, 1.0, 3.0, -2.5)])
    tr = RNG.normal(0, 1, (4, 3))
    coco = forward_numpy(body, betas, go, np.zeros((4, 23, 3)), tr)[2]
    coco[2, :] = np.nan  # a frame without torso takes its neighbour's root
    go_init, tr_init = initial_root(body, betas, coco)
    for t in (0, 1, 3):
        delta = Rotation.from_rotvec(go_init[t]) * Rotation.from_rotvec(go[t]).inv()
        assert delta.magnitude() < 1e-6
        np.testing.assert_allclose(tr_init[t], tr[t], atol=1e-6)
    assert np.isfinite(go_init[2]).all()


def test_continuous_rotvec_keeps_the_rotation_and_removes_the_wrap():
    angles = np.linspace(2.8, 3.5, 15)  # crosses pi about Z
    r = Rotation.from_rotvec(angles[:, None] * [0, 0, 1]).as_rotvec()  # scipy wraps to theta <= pi
    out = continuous_rotvec(r)
    assert np.abs(np.diff(out, axis=0)).max() < 0.1 < np.abs(np.diff(r, axis=0)).max()
    assert np.allclose((Rotation.from_rotvec(out) * Rotation.from_rotvec(r).inv()).magnitude(), 0, atol=1e-9)


# ---- priors: official file layouts ----

def test_gmm_loads_smplify_pickle_layout_and_refuses_code(tmp_path):
    k, d = 3, 69
    a = RNG.normal(size=(k, d, d))
    raw = {"means": RNG.normal(0, 0.2, (k, d)), "covars": a @ a.transpose(0, 2, 1) / d + 0.05 * np.eye(d),
           "weights": np.array([0.2, 0.5, 0.3])}
    path = tmp_path / "gmm_08.pkl"
    with open(path, "wb") as fh:
        pickle.dump(raw, fh, protocol=2)
    prior = load_gmm(path)
    x = RNG.normal(0, 0.2, (4, d))
    expect = -np.log(sum(w * multivariate_normal(m, c).pdf(x) for m, c, w in zip(raw["means"], raw["covars"],
                                                                                 raw["weights"])))
    np.testing.assert_allclose(prior.negative_log_likelihood(torch.as_tensor(x)).numpy(), expect, rtol=1e-8)

    class Evil:
        def __reduce__(self):
            return (eval, ("1 + 1",))

    with open(tmp_path / "evil.pkl", "wb") as fh:
        pickle.dump({"means": Evil()}, fh, protocol=2)
    with pytest.raises(ConfigError, match=r"refusing to unpickle (__builtin__|builtins)\.eval"):
        load_gmm(tmp_path / "evil.pkl")
    with pytest.raises(ConfigError, match="does not exist"):
        load_gmm(tmp_path / "nope.pkl")


class LightningHyperParameters(dict):
    """Stands for the config object a Lightning checkpoint pickles beside the weights."""


def test_vposer_loads_official_v02_05_checkpoint_layout(tmp_path):
    torch.manual_seed(0)
    original = VPoser(num_neurons=24, latent_dim=32).eval()
    state = {f"vp_model.{k}": v for k, v in original.state_dict().items()}
    state["bm_train.v_template"] = torch.zeros(10, 3)  # other modules' keys are ignored, as in human_body_prior
    hyper = LightningHyperParameters(model_params={"num_neurons": 24, "latentD": 32})
    snapshots = tmp_path / "V02_05" / "snapshots"
    snapshots.mkdir(parents=True)
    torch.save({"epoch": 13, "state_dict": state, "hyper_parameters": hyper, "optimizer_states": [{}]},
               snapshots / "V02_05_epoch=13_val_loss=0.03.ckpt")
    loaded = load_vposer(tmp_path / "V02_05")
    x = torch.as_tensor(RNG.normal(0, 0.3, (5, 63)), dtype=torch.float32)
    with torch.no_grad():
        assert torch.allclose(loaded.encode_mean(x), original.encode_mean(x))
        z = torch.randn(2, 32)
        rot = loaded.decode_matrices(z)
        assert torch.allclose(rot, original.decode_matrices(z))
    eye = torch.eye(3).expand_as(rot)
    assert torch.allclose(rot @ rot.transpose(-1, -2), eye, atol=1e-5)  # decodes rotations
    assert not any(p.requires_grad for p in loaded.parameters())
    del state["vp_model.encoder_net.6.weight"]
    torch.save({"state_dict": state}, tmp_path / "broken.ckpt")
    with pytest.raises(ConfigError, match="missing weights"):
        load_vposer(tmp_path / "broken.ckpt")


def test_shipped_priors_load_and_prefer_boxing_poses(priors):
    shapes, _ = make_boxers(load_body_model(), 1, np.random.default_rng(7))
    pose = torch.as_tensor(generate_motion(shapes, 1.0, 30.0, 7).boxers[0].body_pose[None])
    noise = torch.as_tensor(np.random.default_rng(1).normal(0, 0.5, pose.shape))
    with torch.no_grad():
        assert loss_gmm(priors.gmm, pose) < loss_gmm(priors.gmm, pose + noise)
        assert loss_vposer(priors.vposer, pose.float()) < loss_vposer(priors.vposer, (pose + noise).float())


# ---- settings ----

def test_settings_parse_stage_lists_and_name_bad_keys():
    s = parse_settings(FitSettings, {"stages": [{"name": "a", "free": ["global"], "iterations": 5},
                                                {"name": "b", "free": ["global", "body_pose", "betas"],
                                                 "iterations": 7, "prior_scale": 2.0}],
                                     "weights": {"data_3d": 10.0}}, "fit")
    assert s.stages == (FitStage("a", ("global",), 5), FitStage("b", ("global", "body_pose", "betas"), 7, 2.0))
    assert s.weights == LossWeights(data_3d=10.0)
    with pytest.raises(ConfigError, match=r"fit.stages\[0\]'.*unknown key\(s\) iters"):
        parse_settings(FitSettings, {"stages": [{"name": "a", "free": ["global"], "iters": 5}]}, "fit")
    with pytest.raises(ConfigError, match="free must name some of"):
        FitStage("x", ("pose",), 3)
    with pytest.raises(ConfigError, match="overlap_frames"):
        FitSettings(chunk_frames=10, overlap_frames=10)


def test_windows_cover_the_bout_with_the_overlap():
    assert windows(10, 20, 5) == [(0, 10)]
    w = windows(100, 40, 10)
    assert w[0][0] == 0 and w[-1][1] == 100
    assert all(b[0] == a[1] - 10 for a, b in zip(w, w[1:])) and all(b - a <= 40 for a, b in w)


# ---- the fit ----

def _exact_bout(body, n_frames: int, n_cameras: int = 2):
    """One synthetic boxer: true parameters, Joints3D of its exact COCO17 joints, exact 2D keypoints."""
    shapes, _ = make_boxers(body, 1, np.random.default_rng(4))
    boxer = generate_motion(shapes, 2.0, 30.0, 4).boxers[0]
    sl = slice(20, 20 + n_frames)
    truth = {"betas": boxer.shape.betas, "global_orient": boxer.global_orient[sl], "body_pose": boxer.body_pose[sl],
             "transl": boxer.transl[sl]}
    verts, smpl24, coco = forward_numpy(body, truth["betas"], truth["global_orient"], truth["body_pose"],
                                        truth["transl"])
    rig = ring_rig(n_cameras, 640, 480, 0, distortion=True)
    joints = Joints3D(np.arange(n_frames), np.array([7]), rig.names, coco[:, None], np.zeros((n_frames, 1, 17)),
                      np.ones((n_frames, 1, 17, n_cameras), bool), np.full((n_frames, 1, 17), Source.TRIANGULATED,
                                                                           np.int8))
    uv = rig.project(coco)  # (C, T, 17, 2) distorted
    frames = np.tile(np.arange(n_frames), n_cameras)
    cams = np.repeat(np.array(rig.names), n_frames)
    kp = Keypoints2D(frames, cams, np.zeros(len(frames)), uv.reshape(-1, 17, 2), np.ones((len(frames), 17)),
                     np.zeros((len(frames), 4)))
    order = np.lexsort((kp.camera, kp.frame))
    assoc = Association(kp.frame[order], np.full(len(order), 7), kp.camera[order], order, np.zeros(len(order)),
                        np.full(len(order), n_cameras), np.zeros(len(order)), np.zeros(len(order)))
    return truth, verts, smpl24, coco, joints, kp, assoc, rig


def test_fit_recovers_known_pose_and_shape_from_exact_joints(body, priors):
    truth, verts, smpl24, coco, joints, kp, assoc, rig = _exact_bout(body, 12)
    # Run to convergence (the default schedule trades the last millimetres for speed).
    converge = tuple(FitStage(s.name, s.free, 2 * s.iterations, s.prior_scale, s.smooth_scale, s.data_2d_scale)
                     for s in FitSettings().stages)
    settings = FitSettings(weights=LossWeights(smooth=0.0, gmm=1e-4, vposer=1e-4, reg_pose=1e-5, reg_shape=1e-4),
                           shape_frames=12, stages=converge)
    fit = fit_bout(joints, kp, assoc, rig, body, priors, settings, 30.0, bout="exact")
    assert fit.person_id.tolist() == [7] and fit.joints_coco17.shape == (12, 1, 17, 3)
    coco_err = np.linalg.norm(fit.joints_coco17[:, 0] - coco, axis=-1)
    assert coco_err.mean() < 0.004, coco_err.mean()
    fit_verts, fit_smpl24, _ = forward_numpy(body, fit.betas[0], fit.global_orient[:, 0], fit.body_pose[:, 0],
                                             fit.transl[:, 0])
    np.testing.assert_allclose(fit_smpl24, fit.joints_smpl24[:, 0], atol=1e-4)
    assert np.linalg.norm(fit_smpl24 - smpl24, axis=-1).mean() < 0.015
    assert np.linalg.norm(fit_verts - verts, axis=-1).mean() < 0.02
    # Height (the first shape component) is recovered.
    assert abs(fit.betas[0, 0] - truth["betas"][0]) < 0.15


def test_fit_table_round_trip_and_metrics_against_itself(body):
    t, p = 6, 2
    go = np.tile(world_global_orient(np.array([0.0, np.pi]))[None], (t, 1, 1))
    bp = RNG.normal(0, 0.1, (t, p, 23, 3))
    tr = RNG.normal(0, 0.5, (t, p, 3))
    betas = RNG.normal(0, 0.5, (p, 10))
    j24, c17 = np.zeros((t, p, 24, 3)), np.zeros((t, p, 17, 3))
    for i in range(p):
        _, j24[:, i], c17[:, i] = forward_numpy(body, betas[i], go[:, i], bp[:, i], tr[:, i])
    for a in (go, bp, tr, j24, c17):
        a[0, 1] = np.nan  # person 1 absent from frame 0
    fit = SMPLFit(np.arange(10, 10 + t), np.array([3, 5]), betas, go, bp, tr, j24, c17)
    table = fit.to_table()
    assert table.num_rows == t * p - 1
    assert table.schema.field("body_pose").type == pa.list_(pa.float32(), 69)
    back = SMPLFit.from_table(table)
    np.testing.assert_array_equal(back.frame, fit.frame)
    np.testing.assert_allclose(back.joints_coco17, fit.joints_coco17, atol=1e-5)
    np.testing.assert_allclose(back.betas, betas, atol=1e-6)
    assert not back.present[0, 1] and back.present[1:].all()

    # Ground truth equal to the fit (persons renumbered): zero error everywhere.
    frames = np.repeat(fit.frame, p)
    persons = np.tile([1, 0], t)  # fitted person 3 is true person 1
    gt_smpl = gt.smpl_table(frames, persons, np.nan_to_num(go).reshape(-1, 3), np.nan_to_num(bp).reshape(-1, 23, 3),
                            np.nan_to_num(tr).reshape(-1, 3), np.tile(betas, (t, 1)), np.full(t * p, "guard"),
                            np.zeros((t * p, 2), bool), np.zeros(t * p, bool))
    joints_rows = gt.joints3d_table(frames, persons, j24.reshape(-1, 24, 3), c17.reshape(-1, 17, 3))
    tri = Joints3D(fit.frame, fit.person_id, ("c",), c17 + 0.01, np.zeros((t, p, 17)), np.ones((t, p, 17, 1), bool),
                   np.ones((t, p, 17), np.int8))
    m = fit_metrics(fit, gt_smpl, joints_rows, body, tri, fps_hz=30.0)
    assert m["mpjpe_mm"] == pytest.approx(0.0, abs=1e-6) and m["pve_mm"] == pytest.approx(0.0, abs=1e-3)
    assert m["accel_error_mm_s2"] == pytest.approx(0.0, abs=1e-3)
    assert m["triangulated_mpjpe_mm"] == pytest.approx(np.sqrt(3) * 10, rel=1e-6)
    assert m["residual_to_triangulated_mm"] == pytest.approx(np.sqrt(3) * 10, rel=1e-6)
    assert set(fit_metrics(fit, None, None, body, tri)) == {"persons", "frames", "residual_to_triangulated_mm"}
    assert "per_role" not in m

    # True person 0 (fitted person 5) is the referee, his truth 20 mm along x from the fit: the overall figures
    # are the boxer's (exact), the referee's are his own.
    role = np.where(persons == 0, "referee", "boxer")
    shift = np.where(persons == 0, 0.02, 0.0)[:, None]
    joints_ref = gt.joints3d_table(frames, persons, j24.reshape(-1, 24, 3) + shift[:, None] * [1, 0, 0],
                                   c17.reshape(-1, 17, 3) + shift[:, None] * [1, 0, 0], role)
    smpl_ref = gt.smpl_table(frames, persons, np.nan_to_num(go).reshape(-1, 3), np.nan_to_num(bp).reshape(-1, 23, 3),
                             np.nan_to_num(tr).reshape(-1, 3) + shift * [1, 0, 0], np.tile(betas, (t, 1)),
                             np.full(t * p, "guard"), np.zeros((t * p, 2), bool), np.zeros(t * p, bool), role)
    r = fit_metrics(fit, smpl_ref, joints_ref, body, tri, fps_hz=30.0)
    assert r["mpjpe_mm"] == pytest.approx(0.0, abs=1e-6) and r["pve_mm"] == pytest.approx(0.0, abs=1e-3)
    referee = r["per_role"]["referee"]
    assert referee["mpjpe_mm"] == pytest.approx(20.0, abs=1e-6) and referee["pve_mm"] == pytest.approx(20.0, abs=1e-3)
    assert referee["true_persons"] == 1 and r["per_role"]["boxer"]["mpjpe_mm"] == pytest.approx(0.0, abs=1e-6)


# ---- diagnostics ----

def _two_person_inputs(rig, points):
    """points (T, P, 17, 3) -> Keypoints2D of their exact (distorted) projections and the association naming them."""
    t, p = points.shape[:2]
    uv = rig.project(points)  # (C, T, P, 17, 2)
    c_idx, t_idx, p_idx = (a.reshape(-1) for a in np.meshgrid(np.arange(len(rig)), np.arange(t), np.arange(p),
                                                                indexing="ij"))
    kp = Keypoints2D(t_idx, np.array(rig.names)[c_idx], p_idx, uv[c_idx, t_idx, p_idx],
                     np.ones((len(t_idx), 17)), np.zeros((len(t_idx), 4)))
    order = np.lexsort((kp.camera, p_idx, kp.frame))
    assoc = Association(kp.frame[order], p_idx[order] + 3, kp.camera[order], order, p_idx[order],
                        np.full(len(order), len(rig)), np.zeros(len(order)), np.zeros(len(order)))
    return kp, assoc


def test_fit_diagnostics_report_residuals_per_joint_camera_and_frame(body):
    from ringcap.fit import fit_diagnostics

    t, p = 12, 2
    rig = ring_rig(3, 640, 480, 0, distortion=True)
    go = np.tile(world_global_orient(np.array([0.0, np.pi]))[None], (t, 1, 1))
    tr = np.stack([np.tile([0.5, 0.0, 0.0], (t, 1)), np.tile([-0.5, 0.3, 0.0], (t, 1))], axis=1)
    c17 = np.stack([forward_numpy(body, np.zeros(10), go[:, i], np.zeros((t, 23, 3)), tr[:, i])[2] for i in range(p)],
                   axis=1)
    tri_points = c17.copy()
    tri_points[:, 0, :, 0] += 0.010  # person 3: every joint 10 mm off along x
    tri_points[:, 1, 9] += [0.0, 0.0, 0.030]  # person 4: left wrist 30 mm off
    tri_points[3, 1] = np.nan  # person 4 not triangulated in frame 3
    views = np.ones((t, p, 17, 3), bool)
    views[:, 1, :, 2] = False  # person 4 triangulated from two of the three cameras
    tri = Joints3D(np.arange(t), np.array([3, 4]), rig.names, tri_points, np.zeros((t, p, 17)), views,
                   np.where(np.isfinite(tri_points[..., 0]), Source.TRIANGULATED, Source.MISSING).astype(np.int8))
    fit = SMPLFit(np.arange(t), np.array([3, 4]), np.zeros((p, 10)), go, np.zeros((t, p, 23, 3)), tr,
                  np.zeros((t, p, 24, 3)), c17)
    kp, assoc = _two_person_inputs(rig, tri_points)  # the 2D keypoints are the triangulation's projections
    d = fit_diagnostics(fit, tri, kp, assoc, rig, FitSettings())
    a, b = d["per_person"]["3"], d["per_person"]["4"]
    assert a["residual_to_triangulated_mm"] == pytest.approx(10.0, abs=0.01)
    assert a["residual_per_joint_mm"]["nose"] == pytest.approx(10.0, abs=0.01)
    assert b["residual_per_joint_mm"]["left_wrist"] == pytest.approx(30.0, abs=0.01)
    assert b["residual_per_joint_mm"]["right_wrist"] == pytest.approx(0.0, abs=0.01)
    assert b["residual_max_joint_mm"] == pytest.approx(30.0, abs=0.01)
    assert b["residual_to_triangulated_mm"] == pytest.approx(30.0 / 17, abs=0.01)
    assert b["views_per_joint"]["nose"] == 2 and a["mean_views"] == 3
    # The triangulation reprojects exactly onto its keypoints; the fit by its 3D offset seen in each camera.
    expected = np.linalg.norm(rig.project(c17[:, 0]) - rig.project(tri_points[:, 0]), axis=-1).mean(axis=(1, 2))
    for c, name in enumerate(rig.names):
        assert a["reprojection_triangulated_px"][name] == pytest.approx(0.0, abs=1e-3)
        assert a["reprojection_fit_px"][name] == pytest.approx(expected[c], abs=1e-2)
    assert b["reprojection_fit_px"][rig.names[2]] is None  # a view the triangulation did not use
    assert a["frames"] == t and b["bone_length_std_mm"]["fit"] == pytest.approx(0.0, abs=1e-6)
    # Both triangulations keep their bone lengths (constant offsets): no noise, so the ratio is to the floor.
    assert a["triangulation_noise_mm"] == pytest.approx(0.0, abs=1e-3)
    assert a["residual_over_noise"] == pytest.approx(10.0 / NOISE_FLOOR_MM, abs=0.01)
    assert b["residual_over_noise"] == pytest.approx(30.0 / 17 / NOISE_FLOOR_MM, abs=0.01)
    over_time = d["residual_over_time_mm"]
    assert over_time["frame"] == list(range(t)) and over_time["persons"]["4"][3] is None
    assert over_time["persons"]["3"] == pytest.approx([10.0] * t, abs=0.05)


def test_bone_noise_is_the_random_error_of_the_triangulated_joints(body):
    from ringcap.fit.diagnostics import MAXWELL_MEAN, MIN_BONE_FRAMES, bone_noise_mm

    rng = np.random.default_rng(0)
    t = 400
    go = rng.normal(0.0, 1.0, (t, 3))  # a body turning and moving at random: its bones keep their lengths
    c17 = forward_numpy(body, np.zeros(10), go, np.zeros((t, 23, 3)), rng.normal(0.0, 1.0, (t, 3)))[2]
    assert bone_noise_mm(c17) == pytest.approx(0.0, abs=1e-3)
    sigma = 0.010  # m per axis, independent per joint and frame
    noisy = c17 + rng.normal(0.0, sigma, c17.shape)
    assert bone_noise_mm(noisy) == pytest.approx(MAXWELL_MEAN * sigma * 1000.0, rel=0.05)
    assert np.linalg.norm(noisy - c17, axis=-1).mean() * 1000 == pytest.approx(MAXWELL_MEAN * sigma * 1000, rel=0.02)
    # An error shared by all joints of a frame keeps the bones: the estimate is a lower bound, blind to it.
    shifted = c17 + rng.normal(0.0, 0.03, (t, 1, 3))
    assert bone_noise_mm(shifted) == pytest.approx(0.0, abs=1e-3)
    assert np.isnan(bone_noise_mm(noisy[: MIN_BONE_FRAMES - 1]))
    missing = noisy.copy()
    missing[:, 6] = np.nan  # a joint never seen: its bones leave the estimate, the rest still give it
    assert bone_noise_mm(missing) == pytest.approx(MAXWELL_MEAN * sigma * 1000.0, rel=0.06)


def test_loss_terms_add_up_to_the_objective_and_split_by_person(body, priors):
    from ringcap.fit.diagnostics import loss_shares
    from ringcap.fit.optimise import TERMS, _person_terms, objective, objective_terms

    truth, verts, smpl24, coco, joints, kp, assoc, rig = _exact_bout(body, 6)
    fit_body = reduced_body(body, 64, torch.float64)
    g = torch.Generator().manual_seed(0)
    p, t = 2, 6
    params = {"betas": torch.randn(p, 10, generator=g, dtype=torch.float64) * 0.3,
              "global_orient": torch.randn(p, t, 3, generator=g, dtype=torch.float64) * 0.3,
              "body_pose": torch.randn(p, t, 23, 3, generator=g, dtype=torch.float64) * 0.2,
              "transl": torch.randn(p, t, 3, generator=g, dtype=torch.float64) * 0.1}
    target = torch.as_tensor(np.stack([coco, coco + 0.05]))
    data = {"target_3d": target, "confidence_3d": torch.rand(p, t, 17, generator=g, dtype=torch.float64),
            "observed_2d": torch.as_tensor(rig.project(target.numpy(), distort=False)),
            "confidence_2d": torch.rand(len(rig), p, t, 17, generator=g, dtype=torch.float64),
            "projections": torch.as_tensor(rig.projection_matrices())}
    settings = FitSettings(weights=LossWeights(accel=2.0))  # accel is off by default; on here, so every term shows
    vposer = priors.vposer.double()
    pr = replace(priors, vposer=vposer)
    stage = settings.stages[1]
    terms = objective_terms(fit_body, pr, data, params, settings.weights, stage, settings, True)
    assert set(terms) == set(TERMS)
    assert "accel" not in objective_terms(fit_body, pr, data, params, FitSettings().weights, stage, settings, True)
    total = objective(fit_body, pr, data, params, settings.weights, stage, settings, True)
    assert float(total) == pytest.approx(sum(float(v) for v in terms.values()), rel=1e-12)
    per_person = _person_terms(fit_body, pr, data, params, settings.weights, stage, settings, True)
    # The GMM term is reported above the mixture's floor (its least possible value), once per person.
    floor = -float(torch.logsumexp(pr.gmm.log_norm, 0)) * stage.prior_scale * settings.weights.gmm
    expected = [float(terms[k]) - (p * floor if k == "gmm" else 0.0) for k in TERMS]
    np.testing.assert_allclose(per_person.sum(0), expected, rtol=1e-9)
    assert (per_person >= 0).all()
    shares = loss_shares({"pose": {stage.name: per_person}})["pose"][stage.name]
    assert sum(shares.values()) == pytest.approx(1.0, abs=1e-3)
    # A stage without the 2D term reports none.
    first = objective_terms(fit_body, pr, data, params, settings.weights, settings.stages[0], settings, True)
    assert "data_2d" not in first


def test_fit_bout_reports_loss_terms_per_stage_and_person(body, priors):
    from ringcap.fit.optimise import TERMS

    truth, verts, smpl24, coco, joints, kp, assoc, rig = _exact_bout(body, 8)
    fit = fit_bout(joints, kp, assoc, rig, body, priors, FitSettings(shape_frames=4), 30.0, bout="exact")
    assert set(fit.loss_terms) == {"shape", "pose"}
    for stages in fit.loss_terms.values():
        assert list(stages) == [s.name for s in FitSettings().stages]
        assert all(v.shape == (1, len(TERMS)) and (v >= 0).all() for v in stages.values())
    # Exact evidence: freeing the body pose brings the 3D data term well below the root-only stage's.
    assert fit.loss_terms["pose"]["all"][0, 0] < 0.5 * fit.loss_terms["pose"]["orient_transl"][0, 0]


# ---- preconditioning ----

def test_parameter_scales_follow_the_lever_arms(body):
    from ringcap.fit.model import MIN_LEVER_M, parameter_scales
    from ringcap.joints import SMPL24

    s = parameter_scales(body)
    pose = dict(zip(SMPL24[1:], s.body_pose))
    assert s.transl == 1.0 and (s.body_pose > 0).all() and (s.betas > 0).all()
    # The hip carries knee and ankle (long levers), the knee only the ankle, the elbow only the wrist: a joint
    # nearer the end of a chain turns in smaller units (a larger scale).
    assert pose["left_hip"] < pose["left_knee"] and pose["left_shoulder"] < pose["left_elbow"]
    assert pose["spine1"] < pose["neck"] < pose["head"]
    # The ankle carries its keypoint at the joint, wrists and feet none: the keypoints do not see their
    # rotation, which keeps unit scale; every scaled joint has a lever of at least MIN_LEVER_M.
    assert pose["left_ankle"] == pose["left_wrist"] == pose["right_foot"] == 1.0
    assert (s.body_pose[s.body_pose != 1.0] <= np.sqrt(17 / (2 / 3 * MIN_LEVER_M ** 2))).all()
    assert pose["left_knee"] == pytest.approx(pose["right_knee"], rel=1e-3)
    # The first shape component (stature) moves the keypoints most; none gets a larger unit than it.
    assert np.all(s.betas <= s.betas[0] + 1e-12) and s.betas[0] > 1


def test_preconditioning_converges_further_in_the_same_iterations(body, priors):
    truth, verts, smpl24, coco, joints, kp, assoc, rig = _exact_bout(body, 8)
    short = tuple(FitStage(s.name, s.free, max(s.iterations // 3, 3), s.prior_scale, s.smooth_scale,
                           s.data_2d_scale) for s in FitSettings().stages)
    errors = {}
    for precondition in (False, True):
        settings = FitSettings(weights=LossWeights(smooth=0.0, gmm=1e-4, vposer=1e-4, reg_pose=1e-5,
                                                   reg_shape=1e-4), shape_frames=8, stages=short,
                               precondition=precondition)
        fit = fit_bout(joints, kp, assoc, rig, body, priors, settings, 30.0, bout="exact")
        errors[precondition] = np.linalg.norm(fit.joints_coco17[:, 0] - coco, axis=-1).mean()
    assert errors[True] < 0.7 * errors[False], errors


# ---- the 2D term in reference px, the 3D confidence by views ----

def test_scaled_2d_term_is_zero_at_the_truth_and_passes_gradcheck():
    rig = ring_rig(2, 640, 480, 0, distortion=False)
    P = torch.as_tensor(rig.projection_matrices())
    joints = torch.as_tensor(RNG.normal([0, 0, 1.2], 0.3, size=(1, 2, 3, 3)), dtype=torch.float64)
    obs = project(joints, P).detach()
    c2 = torch.rand(2, 1, 2, 3, dtype=torch.float64)
    scale = torch.rand(2, 1, 2, dtype=torch.float64) + 0.2
    assert loss_2d(joints, P, obs, c2, 20.0, scale) == 0
    for moved in _perturbations(joints):
        assert loss_2d(moved, P, obs, c2, 20.0, scale) > 0
    # Scaling the residual by s is the unscaled term of s-times-larger pixels: with s = 2 in the quadratic
    # zone it weighs 4 times as much.
    near = joints + 1e-4
    ratio = loss_2d(near, P, obs, c2, 1e6, torch.full_like(scale, 2.0)) / loss_2d(near, P, obs, c2, 1e6)
    assert float(ratio) == pytest.approx(4.0, rel=1e-6)
    noisy = obs + torch.as_tensor(RNG.normal(0, 15, size=obs.shape))
    x = joints.clone().requires_grad_(True)
    assert torch.autograd.gradcheck(lambda j: loss_2d(j, P, noisy, c2, 20.0, scale), (x,))


def test_pixel_scale_takes_each_view_to_reference_pixels_per_metre():
    from ringcap.fit.stage import _pixel_scale

    rig = ring_rig(3, 640, 480, 0, distortion=False)
    points = RNG.normal([0, 0, 1.0], 0.2, size=(4, 2, 17, 3))
    scale = _pixel_scale(points, rig, 85.0)
    assert scale.shape == (3, 4, 2)
    for c, cam in enumerate(rig):
        z = np.median(cam.world_to_camera(points)[..., 2], axis=-1)
        np.testing.assert_allclose(scale[c], 85.0 * z / (0.5 * (cam.K[0, 0] + cam.K[1, 1])), rtol=1e-9)
    # A person absent from a frame takes his depth over the bout; no reference leaves the pixels alone.
    points[1, 0] = np.nan
    assert np.isfinite(_pixel_scale(points, rig, 85.0)).all()
    assert (_pixel_scale(points, rig, None) == 1).all()


def test_two_view_joints_get_less_3d_confidence(body):
    from ringcap.fit.stage import _observations

    truth, verts, smpl24, coco, joints, kp, assoc, rig = _exact_bout(body, 4, n_cameras=3)
    views = joints.views_used.copy()
    views[:, 0, :5, 2] = False  # the face seen by two of three cameras
    two_view = Joints3D(joints.frame, joints.person_id, joints.cameras, joints.points, joints.reproj_error_px,
                        views, joints.source)
    data = _observations(two_view, kp, assoc, rig, FitSettings(views_full_confidence=3), "exact")
    np.testing.assert_allclose(data.confidence_3d[0, :, :5], 0.5)
    np.testing.assert_allclose(data.confidence_3d[0, :, 5:], 1.0)
    alike = _observations(two_view, kp, assoc, rig, FitSettings(views_full_confidence=2), "exact")
    np.testing.assert_allclose(alike.confidence_3d, 1.0)
