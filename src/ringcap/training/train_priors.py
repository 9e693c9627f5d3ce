"""Train the shipped pose priors on ringcap's own motion library (synthetic boxing and general motion).

``python -m ringcap.training.train_priors --out src/ringcap/fit/assets/`` samples body poses from many seeded
synthetic bouts (:func:`ringcap.synth.motion.generate_motion`), fits a full-covariance Gaussian mixture by EM
(numpy) and a small VPoser v2 (same layout as V02_05, fewer neurons) with Adam, and writes
``ringcap_gmm_{repertoire}.npz``, ``ringcap_vposer_{repertoire}.pt`` and ``priors.build.json`` (boxing) or
``priors_{repertoire}.build.json`` (what was run, on what data, the figures reached); ``assets/PROVENANCE.md``
explains them. ``--repertoire``: ``boxing`` (the boxing generator only), ``general`` (standing, walking, bending,
squatting, sitting, ... from :mod:`ringcap.synth.general`) or ``mixed`` (both, as many general poses as boxing ones).
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import platform
import time
from pathlib import Path

import numpy as np
import torch
from scipy.linalg import solve_triangular
from scipy.special import logsumexp

from ringcap.body import axis_angle_to_matrix, load_body_model
from ringcap.fit.priors import VPOSER_JOINTS, GaussianMixturePrior, VPoser, load_gmm, load_vposer, save_gmm
from ringcap.synth.bodies import make_boxers
from ringcap.synth.general import general_body_poses
from ringcap.synth.motion import generate_motion

REPERTOIRES = ("boxing", "general", "mixed")

log = logging.getLogger("ringcap.training.train_priors")


def sample_poses(n_bouts: int, seconds: float, fps: float, stride: int, seed: int) -> np.ndarray:
    """Body poses (N, 23, 3) rad from ``n_bouts`` seeded synthetic bouts (both boxers), every ``stride``-th frame."""
    body = load_body_model()
    poses: list[np.ndarray] = []
    for b in range(n_bouts):
        bout_seed = seed + b
        shapes, _ = make_boxers(body, 2, np.random.default_rng(bout_seed))
        motion = generate_motion(shapes, seconds, fps, bout_seed)
        poses.extend(boxer.body_pose[::stride] for boxer in motion.boxers)
    return np.concatenate(poses).astype(np.float64)


def sample_general_poses(n_bouts: int, seconds: float, fps: float, stride: int, seed: int) -> np.ndarray:
    """Body poses (N, 23, 3) rad of general motion, two people per seeded sequence, every ``stride``-th frame."""
    poses = [p[::stride] for b in range(n_bouts) for p in general_body_poses(seconds, fps, seed + b, n_people=2)]
    return np.concatenate(poses).astype(np.float64)


def sample_repertoire(repertoire: str, n_bouts: int, seconds: float, fps: float, stride: int, seed: int
                      ) -> np.ndarray:
    """Training poses (N, 23, 3) rad of ``repertoire`` (see :data:`REPERTOIRES`); mixed = boxing then general."""
    if repertoire not in REPERTOIRES:
        raise ValueError(f"repertoire must be one of {REPERTOIRES}, got {repertoire!r}")
    parts = []
    if repertoire in ("boxing", "mixed"):
        parts.append(sample_poses(n_bouts, seconds, fps, stride, seed))
    if repertoire in ("general", "mixed"):
        parts.append(sample_general_poses(n_bouts, seconds, fps, stride, seed))
    return np.concatenate(parts)


def fit_gmm(x: np.ndarray, n_components: int, min_variance: float, iterations: int, seed: int
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """EM for a full-covariance mixture: x (N, D) -> means (K, D), covars (K, D, D), weights (K,), mean log-lik.

    ``min_variance`` (units of x squared) is added to every covariance's diagonal: poses the library never varies
    keep a finite, not infinite, precision.
    """
    rng = np.random.default_rng(seed)
    n, d = x.shape
    # k-means++ seeding of the means.
    picks = [x[rng.integers(n)]]
    for _ in range(1, n_components):
        d2 = np.min(((x[:, None] - np.array(picks)[None]) ** 2).sum(-1), axis=1)
        picks.append(x[rng.choice(n, p=d2 / d2.sum())])
    means = np.array(picks)
    covars = np.repeat((np.cov(x.T) + min_variance * np.eye(d))[None], n_components, axis=0)
    weights = np.full(n_components, 1.0 / n_components)
    mean_ll = -np.inf
    for _ in range(iterations):
        chol = np.linalg.cholesky(covars)
        maha = np.stack([(solve_triangular(chol[k], (x - means[k]).T, lower=True) ** 2).sum(0)
                         for k in range(n_components)], axis=1)  # (N, K)
        log_det = 2 * np.log(np.diagonal(chol, axis1=1, axis2=2)).sum(-1)
        log_p = np.log(weights) - 0.5 * (d * math.log(2 * math.pi) + log_det) - 0.5 * maha
        ll = logsumexp(log_p, axis=1)
        resp = np.exp(log_p - ll[:, None])
        nk = resp.sum(0) + 1e-12
        weights = nk / n
        means = resp.T @ x / nk[:, None]
        for k in range(n_components):
            diff = x - means[k]
            covars[k] = (resp[:, k, None] * diff).T @ diff / nk[k] + min_variance * np.eye(d)
        if ll.mean() - mean_ll < 1e-6:
            mean_ll = float(ll.mean())
            break
        mean_ll = float(ll.mean())
    return means, covars, weights, mean_ll


def train_vposer(poses: np.ndarray, hidden: int, latent: int, epochs: int, kl_weight: float, seed: int
                 ) -> tuple[VPoser, dict[str, float]]:
    """VPoser on (N, 21, 3) rad poses: loss = mean squared error of the decoded rotation matrices + kl_weight KL."""
    torch.manual_seed(seed)
    model = VPoser(hidden, latent).double()
    x = torch.as_tensor(poses.reshape(len(poses), -1))
    target = axis_angle_to_matrix(x.reshape(-1, VPOSER_JOINTS, 3))
    optimiser = torch.optim.Adam(model.parameters(), lr=1e-3, weight_decay=1e-5)
    schedule = torch.optim.lr_scheduler.CosineAnnealingLR(optimiser, epochs)
    batch = 256
    stats: dict[str, float] = {}
    for _ in range(epochs):
        model.train()
        for idx in torch.randperm(len(x)).split(batch):
            q = model.encode(x[idx])
            rec = model.decode_matrices(q.rsample())
            recon = ((rec - target[idx]) ** 2).sum((-1, -2)).mean()
            kl = torch.distributions.kl_divergence(q, torch.distributions.Normal(0.0, 1.0)).sum(-1).mean()
            loss = recon + kl_weight * kl
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
        schedule.step()
    model.eval()
    with torch.no_grad():
        q = model.encode(x)
        rec = model.decode_matrices(q.mean)
        err = torch.linalg.matrix_norm(rec - target).mean()
        stats = {"recon_frobenius_mean": float(err), "latent_mean_sq_norm": float((q.mean ** 2).sum(-1).mean()),
                 "kl_mean": float(torch.distributions.kl_divergence(q, torch.distributions.Normal(0.0, 1.0))
                                  .sum(-1).mean())}
    return model.float(), stats


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="output directory (e.g. src/ringcap/fit/assets/)")
    parser.add_argument("--bouts", type=int, default=40, help="synthetic bouts sampled")
    parser.add_argument("--seconds", type=float, default=20.0, help="length of each bout, s")
    parser.add_argument("--stride", type=int, default=3, help="keep every n-th frame (30 fps)")
    parser.add_argument("--seed", type=int, default=1000, help="first bout seed (the demo bouts use small seeds)")
    parser.add_argument("--components", type=int, default=8, help="GMM components (SMPLify: 8)")
    parser.add_argument("--min-variance", type=float, default=0.05 ** 2, help="GMM diagonal floor, rad^2")
    parser.add_argument("--hidden", type=int, default=128, help="VPoser neurons per layer (V02_05: 512)")
    parser.add_argument("--latent", type=int, default=32, help="VPoser latent size (V02_05: 32)")
    parser.add_argument("--epochs", type=int, default=30, help="VPoser training epochs")
    parser.add_argument("--kl-weight", type=float, default=5e-3, help="VPoser KL weight")
    parser.add_argument("--repertoire", choices=REPERTOIRES, default="boxing",
                        help="training motion: boxing, general or mixed (both)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    torch.set_num_threads(max(1, min(2, torch.get_num_threads())))
    args.out.mkdir(parents=True, exist_ok=True)

    t0 = time.time()
    poses = sample_repertoire(args.repertoire, args.bouts, args.seconds, 30.0, args.stride, args.seed)
    log.info("sampled %d poses in %.1f s", len(poses), time.time() - t0)
    rng = np.random.default_rng(args.seed)
    order = rng.permutation(len(poses))
    held_out, train = order[: len(poses) // 10], order[len(poses) // 10:]

    t1 = time.time()
    flat = poses.reshape(len(poses), -1)
    means, covars, weights, train_ll = fit_gmm(flat[train], args.components, args.min_variance, 200, args.seed)
    gmm_path = args.out / f"ringcap_gmm_{args.repertoire}.npz"
    save_gmm(GaussianMixturePrior(means, covars, weights), gmm_path)
    gmm = load_gmm(gmm_path)
    with torch.no_grad():
        held_nll = float(gmm.negative_log_likelihood(torch.as_tensor(flat[held_out])).mean())
    log.info("GMM: train mean log-lik %.2f, held-out mean NLL %.2f (%.1f s)", train_ll, held_nll, time.time() - t1)

    t2 = time.time()
    body21 = poses[:, :VPOSER_JOINTS]
    vposer, stats = train_vposer(body21[train], args.hidden, args.latent, args.epochs, args.kl_weight, args.seed)
    vposer_path = args.out / f"ringcap_vposer_{args.repertoire}.pt"
    torch.save({f"vp_model.{k}": v for k, v in vposer.state_dict().items()}, vposer_path)
    check = load_vposer(vposer_path)
    with torch.no_grad():
        held = torch.as_tensor(body21[held_out].reshape(len(held_out), -1), dtype=torch.float32)
        z = check.encode_mean(held)
        held_err = float(torch.linalg.matrix_norm(check.decode_matrices(z) - axis_angle_to_matrix(
            held.reshape(-1, VPOSER_JOINTS, 3))).mean())
    log.info("VPoser: %s, held-out reconstruction %.4f (%.1f s)", stats, held_err, time.time() - t2)

    record = {
        "command": "python -m ringcap.training.train_priors " + " ".join(argv or []),
        "args": {k: (str(v) if isinstance(v, Path) else v) for k, v in vars(args).items()},
        "poses": int(len(poses)), "train": int(len(train)), "held_out": int(len(held_out)),
        "gmm": {"file": gmm_path.name, "bytes": gmm_path.stat().st_size, "train_mean_loglik": train_ll,
                "held_out_mean_nll": held_nll},
        "vposer": {"file": vposer_path.name, "bytes": vposer_path.stat().st_size, **stats,
                   "held_out_recon_frobenius_mean": held_err},
        "seconds": round(time.time() - t0, 1), "torch": torch.__version__, "numpy": np.__version__,
        "python": platform.python_version(),
    }
    record_name = "priors.build.json" if args.repertoire == "boxing" else f"priors_{args.repertoire}.build.json"
    (args.out / record_name).write_text(json.dumps(record, indent=1), encoding="utf-8")
    log.info("wrote %s, %s and %s to %s", gmm_path.name, vposer_path.name, record_name, args.out)


if __name__ == "__main__":
    main()
