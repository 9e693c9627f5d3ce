"""The general-motion generator and the mixed (boxing + general) pose priors against the boxing-only ones.

The priors are judged where a prior matters: a body pose recovered from partial, noisy 3D joints (wrists, ankles and
the extremities hidden, so the knees' and elbows' bends come from the prior) on motion neither prior was
trained on (general seeds 7 and 8, boxing seed 900; the shipped priors used seeds 1000 on).
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from ringcap.body import axis_angle_to_matrix, load_body_model, rest_joints
from ringcap.fit.priors import ASSETS, VPOSER_JOINTS, Priors, load_priors
from ringcap.joints import SMPL24, SMPL24_PARENTS
from ringcap.synth import general
from ringcap.synth import kinematics as kin
from ringcap.synth.bodies import make_boxers
from ringcap.synth.motion import generate_motion

BOXING = (ASSETS / "ringcap_gmm_boxing.npz", ASSETS / "ringcap_vposer_boxing.pt")
MIXED = (ASSETS / "ringcap_gmm_mixed.npz", ASSETS / "ringcap_vposer_mixed.pt")
HIDDEN = ("left_ankle", "right_ankle", "left_foot", "right_foot", "left_wrist", "right_wrist", "left_hand",
          "right_hand")
OBSERVED = [i for i, name in enumerate(SMPL24) if name not in HIDDEN]
NOISE_M = 0.02


def _fk(rest: torch.Tensor, body_pose: torch.Tensor) -> torch.Tensor:
    """rest (24, 3) m, body_pose (N, 23, 3) rad -> joints (N, 24, 3) m, identity root at the origin."""
    rot = axis_angle_to_matrix(body_pose)
    glob: list[torch.Tensor] = [torch.eye(3, dtype=rest.dtype).expand(len(body_pose), 3, 3)]
    pos: list[torch.Tensor] = [rest[0].expand(len(body_pose), 3)]
    for k in range(1, 24):
        p = SMPL24_PARENTS[k]
        glob.append(glob[p] @ rot[:, k - 1])
        pos.append(pos[p] + glob[p] @ (rest[k] - rest[p]))
    return torch.stack(pos, 1)


def prior_fit_error_mm(priors: Priors, poses: np.ndarray, seed: int, iterations: int = 60,
                       prior_weight: float = 1.0) -> float:
    """MPJPE (mm, all 24 joints) of the MAP body pose given the OBSERVED joints with NOISE_M noise.

    Loss: sum ||J_obs - J(theta)||^2 / NOISE_M^2 / 2 + prior_weight (GMM NLL(theta) + ||z(theta)||^2 / 2), LBFGS
    from the zero pose; the root is known (identity) so that only the body pose is judged.
    """
    body = load_body_model()
    rest = torch.as_tensor(rest_joints(body, np.zeros(body.num_betas)), dtype=torch.float32)
    truth_pose = torch.as_tensor(poses, dtype=torch.float32)
    with torch.no_grad():
        truth = _fk(rest, truth_pose)
    rng = np.random.default_rng(seed)
    observed = truth[:, OBSERVED] + torch.as_tensor(rng.normal(0, NOISE_M, (len(poses), len(OBSERVED), 3)),
                                                    dtype=torch.float32)
    theta = torch.zeros_like(truth_pose, requires_grad=True)
    opt = torch.optim.LBFGS([theta], max_iter=iterations, line_search_fn="strong_wolfe", history_size=20)

    def closure() -> torch.Tensor:
        opt.zero_grad()
        data = ((_fk(rest, theta)[:, OBSERVED] - observed) ** 2).sum() / (2 * NOISE_M**2)
        flat = theta.reshape(len(theta), -1)
        z = priors.vposer.encode_mean(flat[:, : 3 * VPOSER_JOINTS])
        loss = data + prior_weight * (priors.gmm.negative_log_likelihood(flat).sum() + 0.5 * (z**2).sum())
        loss.backward()
        return loss

    opt.step(closure)
    with torch.no_grad():
        return float(torch.linalg.norm(_fk(rest, theta) - truth, dim=-1).mean() * 1000)


def held_out_nll(priors: Priors, poses: np.ndarray) -> float:
    """Mean GMM negative log-likelihood (nats) of (N, 23, 3) rad poses."""
    with torch.no_grad():
        return float(priors.gmm.negative_log_likelihood(torch.as_tensor(poses.reshape(len(poses), -1))).mean())


def general_poses(seed: int, seconds: float = 12.0, stride: int = 6) -> np.ndarray:
    return np.concatenate([p[::stride] for p in general.general_body_poses(seconds, 30.0, seed, n_people=2)])


def boxing_poses(seed: int, seconds: float = 12.0, stride: int = 6) -> np.ndarray:
    body = load_body_model()
    shapes, _ = make_boxers(body, 2, np.random.default_rng(seed))
    motion = generate_motion(shapes, seconds, 30.0, seed)
    return np.concatenate([b.body_pose[::stride] for b in motion.boxers])


@pytest.fixture(scope="module")
def priors() -> dict[str, Priors]:
    torch.set_num_threads(1)
    return {"boxing": load_priors(*BOXING), "mixed": load_priors(*MIXED)}


def test_general_motion_is_seeded_limited_and_covers_the_activities() -> None:
    a = general.general_body_poses(6.0, 30.0, seed=3)
    b = general.general_body_poses(6.0, 30.0, seed=3)
    assert a[0].shape == (180, 23, 3)
    np.testing.assert_array_equal(a[0], b[0])
    assert not np.allclose(a[0], general.general_body_poses(6.0, 30.0, seed=4)[0])
    ch, label = general.general_channels(9000, 30.0, np.random.default_rng(0))
    assert set(label) == set(general.ACTIVITIES)
    lo = np.array([general._limit(n)[0] for n in general.CHANNELS])
    hi = np.array([general._limit(n)[1] for n in general.CHANNELS])
    assert np.all(ch >= lo) and np.all(ch <= hi)
    # Smooth: no channel faster than 600 deg/s (an arm dropped from overhead in one 0.6 s blend: ~520 deg/s).
    assert np.abs(np.diff(ch, axis=0)).max() * 30.0 < 600.0


def test_channels_move_the_body_as_named() -> None:
    """A squat lowers the hips toward the ankles, arms overhead put the hands above the head, a forward bend puts
    the head in front of the pelvis (canonical frame: Y up, +Z forward)."""
    body = load_body_model()
    rest = rest_joints(body, np.zeros(body.num_betas))
    j = kin.J

    def joints(**channels: float) -> np.ndarray:
        ch = np.zeros((1, len(general.CHANNELS)))
        for name, value in channels.items():
            ch[0, general.CH[name]] = value
        local = np.concatenate([np.eye(3)[None, None], kin.matrix_from_rotvec(general.channels_to_body_pose(ch))],
                               1)
        return kin.forward_kinematics(rest, local, np.zeros((1, 3)))[0][0]

    stand = joints()
    squat = joints(l_hip_flex=100, r_hip_flex=100, l_knee=120, r_knee=120)
    assert stand[j["pelvis"], 1] - stand[j["left_ankle"], 1] > 0.7
    assert squat[j["pelvis"], 1] - squat[j["left_ankle"], 1] < 0.45
    assert squat[j["left_knee"], 2] > 0.3  # knees forward
    over = joints(l_sh_elev=165, r_sh_elev=165)
    assert over[j["left_hand"], 1] > over[j["head"], 1] and over[j["right_hand"], 1] > over[j["head"], 1]
    hanging = joints()
    assert hanging[j["left_hand"], 1] < hanging[j["left_shoulder"], 1] - 0.4
    bend = joints(spine_flex=80)
    assert bend[j["head"], 2] > 0.35


def test_general_bout_motion_stands_on_the_floor_apart() -> None:
    body = load_body_model()
    shapes, _ = make_boxers(body, 2, np.random.default_rng(5))
    motion = general.general_bout_motion(shapes, 4.0, 30.0, seed=5)
    assert motion.n_frames == 120 and not motion.clinch.any()
    expected = general.general_body_poses(4.0, 30.0, 5, n_people=2)
    for person, shape, pose in zip(motion.boxers, shapes, expected):
        np.testing.assert_allclose(person.body_pose, pose)
        ankles = person.joints[:, [kin.J["left_ankle"], kin.J["right_ankle"]], 2]
        np.testing.assert_allclose(ankles.min(axis=1), shape.ankle_height_m, atol=1e-9)
        assert person.planted.any(axis=1).all()  # the lower foot is down in every frame
        assert set(person.action) <= set(general.ACTIVITIES)
        # the stored joints are the body's forward kinematics of the stored parameters
        local = kin.matrix_from_rotvec(np.concatenate([person.global_orient[:, None], person.body_pose], 1))
        np.testing.assert_allclose(kin.forward_kinematics(shape.rest_joints, local, person.transl)[0],
                                   person.joints, atol=1e-9)
    a, b = (p.joints[:, :, :2] for p in motion.boxers)
    assert np.linalg.norm(a[:, :, None] - b[:, None], axis=-1).min() > 0.3


def test_training_repertoires() -> None:
    from ringcap.training.train_priors import sample_repertoire

    boxing = sample_repertoire("boxing", 1, 2.0, 30.0, 3, 1000)
    mixed = sample_repertoire("mixed", 1, 2.0, 30.0, 3, 1000)
    assert boxing.shape == (40, 23, 3) and mixed.shape == (80, 23, 3)
    np.testing.assert_array_equal(mixed[:40], boxing)
    np.testing.assert_allclose(mixed[40:], sample_repertoire("general", 1, 2.0, 30.0, 3, 1000))
    with pytest.raises(ValueError, match="repertoire"):
        sample_repertoire("ballet", 1, 2.0, 30.0, 3, 1000)


def test_mixed_prior_recovers_general_motion_better(priors: dict[str, Priors]) -> None:
    poses = general_poses(seed=7)
    errors = {k: prior_fit_error_mm(p, poses, seed=1) for k, p in priors.items()}
    nll = {k: held_out_nll(p, poses) for k, p in priors.items()}
    print(f"general seed 7: fit error {errors}, GMM NLL {nll}")
    assert errors["mixed"] < errors["boxing"] - MARGIN_GENERAL_MM
    assert nll["mixed"] < nll["boxing"] - MARGIN_GENERAL_NATS


def test_mixed_prior_is_not_worse_on_boxing_likelihood(priors: dict[str, Priors]) -> None:
    """Held-out boxing poses keep nearly their likelihood (measured: GMM NLL -126.5 boxing-only, -119.5 mixed).

    Not asserted, measured at the same time: the partial-evidence fit above on these boxing poses gets 25.3 mm
    with the boxing-only prior and 101.9 mm with the mixed one (the hidden forearms' guard bend is no longer the
    only thing the prior knows), which is why the mixed prior is opt-in and not the default.
    """
    poses = boxing_poses(seed=900)
    nll = {k: held_out_nll(p, poses) for k, p in priors.items()}
    print(f"boxing seed 900: GMM NLL {nll}")
    assert nll["mixed"] < nll["boxing"] + MARGIN_BOXING_NATS


MARGIN_GENERAL_MM = 50.0  # measured: 123.8 mm boxing-only, 51.3 mm mixed
MARGIN_GENERAL_NATS = 100.0  # measured: GMM NLL 439.6 boxing-only, -99.7 mixed
MARGIN_BOXING_NATS = 10.0  # measured: 7.0 nats worse


def test_general_synthetic_bout_is_opt_in(tmp_path) -> None:
    import json

    import pyarrow.parquet as pq

    from ringcap.errors import ConfigError
    from ringcap.synth import SynthSettings, synthesize_bout

    body = load_body_model()
    tiny = dict(seed=3, seconds=0.5, n_cameras=1, width=64, height=48)
    boxing = synthesize_bout(SynthSettings("tiny", **tiny), tmp_path / "a", body=body)
    moving = synthesize_bout(SynthSettings("tiny", repertoire="general", **tiny), tmp_path / "b", body=body)
    assert "repertoire" not in json.loads(boxing.manifest.read_text())["settings"]  # default bouts as before
    assert json.loads(moving.manifest.read_text())["settings"]["repertoire"] == "general"
    smpl = pq.read_table(moving.smpl).to_pandas()
    expected = general.general_body_poses(0.5, 30.0, 3, n_people=2)[0]
    got = np.stack(smpl[smpl["person"] == 0]["body_pose"].to_numpy())
    np.testing.assert_allclose(got.reshape(expected.shape), expected, atol=1e-6)
    with pytest.raises(ConfigError, match="repertoire"):
        SynthSettings("tiny", repertoire="ballet", **tiny).validate()
