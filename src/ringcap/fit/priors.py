"""Pose priors of the kinematic fit: SMPLify's Gaussian mixture and VPoser v2, loaded by path.

GMM files
    SMPLify's official ``gmm_08.pkl`` (a Python 2 pickle of a dict with ``means`` (K, 69), ``covars``
    (K, 69, 69) and ``weights`` (K,), over the 23 SMPL body joints' axis-angle) is read with a restricted unpickler
    (numpy arrays and builtins only). ringcap's own priors are ``.npz`` files with the same three keys.
VPoser files
    The architecture is VPoser v2 (human_body_prior ``V02_05``): 63-D body pose (SMPL joints 1..21, axis-angle)
    -> 32-D latent, with identical module names, so official checkpoints load unchanged. Accepted: the official
    experiment directory (``<dir>/snapshots/*.ckpt``, the last by name), a PyTorch Lightning ``.ckpt`` whose
    ``state_dict`` keys start with ``vp_model.`` (stripped, as human_body_prior's ``load_model`` does; keys of other
    modules, e.g. a body model's buffers, are ignored), or a plain state-dict ``.pt``. Key map (after stripping):
    ``encoder_net.1`` BatchNorm1d(63), ``encoder_net.2`` Linear(63, H), ``encoder_net.4`` BatchNorm1d(H),
    ``encoder_net.6`` / ``.7`` Linear(H, H), ``encoder_net.8.mu`` / ``.logvar`` Linear(H, 32), ``decoder_net.0``
    Linear(32, H), ``decoder_net.3`` Linear(H, H), ``decoder_net.5`` Linear(H, 126); H (512 in V02_05) and the
    latent size are read from the weights. Checkpoints are unpickled with every class outside torch's tensor
    rebuilders and plain containers replaced by an inert stub (Lightning's hyper-parameters), so loading runs no
    code from the file.
"""

from __future__ import annotations

import io
import math
import pickle
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from ringcap.errors import ConfigError

ASSETS = Path(__file__).resolve().parent / "assets"
# The shipped priors' training motion: "boxing" (the synthetic boxing repertoire) or "mixed" (boxing and general
# motion, ringcap.synth.general; priors_mixed.build.json). The default is this one line.
DEFAULT_REPERTOIRE = "boxing"
DEFAULT_GMM = ASSETS / f"ringcap_gmm_{DEFAULT_REPERTOIRE}.npz"
DEFAULT_VPOSER = ASSETS / f"ringcap_vposer_{DEFAULT_REPERTOIRE}.pt"
VPOSER_JOINTS = 21
_CHECKPOINT_PREFIX = "vp_model."


class GaussianMixturePrior(nn.Module):
    """Full-covariance Gaussian mixture over the flattened body pose; arrays become float64 buffers.

    means (K, D), covars (K, D, D), weights (K,) summing to 1. D = 69 (23 joints) or 63 (21 joints): the first D
    values of the pose are scored.
    """

    means: torch.Tensor  # (K, D) buffers, declared for type checkers
    inv_chol: torch.Tensor  # (K, D, D)
    log_norm: torch.Tensor  # (K,)

    def __init__(self, means: np.ndarray, covars: np.ndarray, weights: np.ndarray, name: str = "gmm") -> None:
        super().__init__()
        means, covars, weights = (np.asarray(a, dtype=np.float64) for a in (means, covars, weights))
        k, d = means.shape
        if covars.shape != (k, d, d) or weights.shape != (k,):
            raise ConfigError(f"GMM prior {name}: means {means.shape}, covars {covars.shape}, weights "
                              f"{weights.shape} do not agree")
        try:
            chol = np.linalg.cholesky(covars)
        except np.linalg.LinAlgError as exc:
            raise ConfigError(f"GMM prior {name}: a covariance is not positive definite") from exc
        self.name = name
        self.dim = d
        inv_chol = np.linalg.inv(chol)
        log_det = 2.0 * np.log(np.diagonal(chol, axis1=1, axis2=2)).sum(-1)
        log_norm = np.log(weights / weights.sum()) - 0.5 * (d * math.log(2 * math.pi) + log_det)
        self.register_buffer("means", torch.as_tensor(means))
        self.register_buffer("inv_chol", torch.as_tensor(inv_chol))  # L^-1 with covar = L L^T
        self.register_buffer("log_norm", torch.as_tensor(log_norm))  # log w_k - log((2 pi)^(D/2) |covar_k|^(1/2))
        self.covars, self.weights = covars, weights / weights.sum()

    def negative_log_likelihood(self, pose: torch.Tensor) -> torch.Tensor:
        """pose (N, >= D) rad, flattened body pose -> (N,) nats: -log sum_k w_k N(pose; mu_k, covar_k)."""
        x = pose[:, : self.dim]
        diff = x[:, None, :] - self.means.to(x.dtype)  # (N, K, D)
        white = torch.einsum("kij,nkj->nki", self.inv_chol.to(x.dtype), diff)
        log_comp = self.log_norm.to(x.dtype) - 0.5 * (white * white).sum(-1)
        return -torch.logsumexp(log_comp, dim=-1)

    def nll_floor(self) -> torch.Tensor:
        """The least value :meth:`negative_log_likelihood` can take bounded from below, nats (a 0-d tensor):
        -log sum_k of the components' peak densities (a mixture's likelihood can be negative; above this it is not)."""
        return -torch.logsumexp(self.log_norm, 0)


class _NormalDistDecoder(nn.Module):
    """VPoser's latent head: features -> Normal(mu, softplus(logvar))."""

    def __init__(self, num_feat_in: int, latent_dim: int) -> None:
        super().__init__()
        self.mu = nn.Linear(num_feat_in, latent_dim)
        self.logvar = nn.Linear(num_feat_in, latent_dim)

    def forward(self, features: torch.Tensor) -> torch.distributions.Normal:
        return torch.distributions.Normal(self.mu(features), F.softplus(self.logvar(features)))


class _ContinuousRotationDecoder(nn.Module):
    """(N, J*6) -> (N*J, 3, 3): Gram-Schmidt of two 3-vectors (Zhou et al.'s 6-D rotation), VPoser v2's layout."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        pairs = x.reshape(-1, 3, 2)
        b1 = F.normalize(pairs[:, :, 0], dim=1)
        b2 = F.normalize(pairs[:, :, 1] - (b1 * pairs[:, :, 1]).sum(1, keepdim=True) * b1, dim=-1)
        return torch.stack([b1, b2, torch.cross(b1, b2, dim=1)], dim=-1)


class _Flatten(nn.Module):
    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x.reshape(x.shape[0], -1)


class VPoser(nn.Module):
    """VPoser v2 (V02_05 layout): body pose (N, 63) rad axis-angle -> latent Normal (N, latent_dim)."""

    def __init__(self, num_neurons: int = 512, latent_dim: int = 32) -> None:
        super().__init__()
        self.num_joints = VPOSER_JOINTS
        self.latent_dim = latent_dim
        n_features = self.num_joints * 3
        self.encoder_net = nn.Sequential(
            _Flatten(), nn.BatchNorm1d(n_features), nn.Linear(n_features, num_neurons), nn.LeakyReLU(),
            nn.BatchNorm1d(num_neurons), nn.Dropout(0.1), nn.Linear(num_neurons, num_neurons),
            nn.Linear(num_neurons, num_neurons), _NormalDistDecoder(num_neurons, latent_dim))
        self.decoder_net = nn.Sequential(
            nn.Linear(latent_dim, num_neurons), nn.LeakyReLU(), nn.Dropout(0.1), nn.Linear(num_neurons, num_neurons),
            nn.LeakyReLU(), nn.Linear(num_neurons, self.num_joints * 6), _ContinuousRotationDecoder())

    def encode(self, pose_body: torch.Tensor) -> torch.distributions.Normal:
        """(N, 63) rad -> the latent posterior q(z | pose)."""
        return self.encoder_net(pose_body)

    def encode_mean(self, pose_body: torch.Tensor) -> torch.Tensor:
        """(N, 63) rad -> (N, latent_dim) posterior mean, the z(theta) of L_VPoser."""
        return self.encoder_net(pose_body).mean

    def decode_matrices(self, z: torch.Tensor) -> torch.Tensor:
        """(N, latent_dim) -> (N, 21, 3, 3) joint rotation matrices."""
        return self.decoder_net(z).reshape(z.shape[0], self.num_joints, 3, 3)


@dataclass(frozen=True, eq=False)
class Priors:
    """The two pose priors of the fit (modules in eval mode, parameters frozen)."""

    gmm: GaussianMixturePrior
    vposer: VPoser


def load_gmm(path: str | Path | None = None) -> GaussianMixturePrior:
    """SMPLify's ``gmm_08.pkl`` or a ringcap ``.npz`` (keys means, covars, weights); None: the shipped prior."""
    path = Path(path) if path is not None else DEFAULT_GMM
    if not path.is_file():
        raise ConfigError(f"GMM prior file {path} does not exist")
    try:
        if path.suffix == ".npz":
            with np.load(path) as npz:
                raw = {k: npz[k] for k in npz.files}
        else:
            with open(path, "rb") as fh:
                raw = _NumpyOnlyUnpickler(fh, encoding="latin1").load()
    except (OSError, ValueError, pickle.UnpicklingError, EOFError) as exc:
        raise ConfigError(f"GMM prior file {path}: unreadable ({exc})") from exc
    missing = [k for k in ("means", "covars", "weights") if k not in raw]
    if missing:
        raise ConfigError(f"GMM prior file {path}: missing {missing} (expected SMPLify's means, covars, weights)")
    return GaussianMixturePrior(raw["means"], raw["covars"], raw["weights"], name=str(path))


def save_gmm(prior: GaussianMixturePrior, path: str | Path) -> None:
    """Write ``prior`` as a ringcap ``.npz`` (float32 arrays, SMPLify's key names)."""
    np.savez_compressed(path, means=prior.means.numpy().astype(np.float32),
                        covars=prior.covars.astype(np.float32), weights=prior.weights.astype(np.float32))


def load_vposer(path: str | Path | None = None) -> VPoser:
    """A VPoser v2 checkpoint (see the module docstring for the accepted layouts); None: the shipped prior.

    Returns the module in eval mode with frozen float32 parameters.
    """
    path = Path(path) if path is not None else DEFAULT_VPOSER
    if path.is_dir():
        found = sorted((path / "snapshots").glob("*.ckpt")) or sorted(path.glob("*.ckpt"))
        if not found:
            raise ConfigError(f"VPoser directory {path}: no snapshots/*.ckpt")
        path = found[-1]
    if not path.is_file():
        raise ConfigError(f"VPoser file {path} does not exist")
    try:
        blob = torch.load(path, map_location="cpu", pickle_module=_checkpoint_pickle, weights_only=False)
    except (OSError, RuntimeError, pickle.UnpicklingError, EOFError) as exc:
        raise ConfigError(f"VPoser file {path}: unreadable ({exc})") from exc
    state = blob.get("state_dict", blob) if isinstance(blob, dict) else None
    if not isinstance(state, dict):
        raise ConfigError(f"VPoser file {path}: expected a state dict or a checkpoint with 'state_dict'")
    state = {k[len(_CHECKPOINT_PREFIX):] if k.startswith(_CHECKPOINT_PREFIX) else k: v for k, v in state.items()}
    try:
        hidden, n_in = state["encoder_net.2.weight"].shape
        latent = state["encoder_net.8.mu.weight"].shape[0]
    except KeyError as exc:
        raise ConfigError(f"VPoser file {path}: no VPoser v2 encoder weights ({exc} missing)") from exc
    if n_in != 3 * VPOSER_JOINTS:
        raise ConfigError(f"VPoser file {path}: encoder takes {n_in} values, VPoser v2 takes {3 * VPOSER_JOINTS}")
    model = VPoser(int(hidden), int(latent))
    wanted = model.state_dict()
    missing = sorted(set(wanted) - set(state))
    if missing:
        raise ConfigError(f"VPoser file {path}: missing weights {missing[:4]}")
    try:
        model.load_state_dict({k: state[k] for k in wanted})
    except RuntimeError as exc:
        raise ConfigError(f"VPoser file {path}: weights do not fit the VPoser v2 layout ({exc})") from exc
    model.eval()
    for p in model.parameters():
        p.requires_grad_(False)
    return model


def load_priors(gmm_path: str | Path | None = None, vposer_path: str | Path | None = None) -> Priors:
    """Both priors by path (None: the shipped ones trained on the synthetic boxing repertoire)."""
    return Priors(load_gmm(gmm_path), load_vposer(vposer_path))


class _NumpyOnlyUnpickler(pickle.Unpickler):
    """Unpickles numpy arrays, dicts and scalars; refuses every other class."""

    _ALLOWED = {("numpy", "ndarray"), ("numpy", "dtype"), ("numpy.core.multiarray", "_reconstruct"),
                ("numpy._core.multiarray", "_reconstruct"), ("numpy.core.multiarray", "scalar"),
                ("numpy._core.multiarray", "scalar"), ("_codecs", "encode"), ("copy_reg", "_reconstructor"),
                ("copyreg", "_reconstructor"), ("__builtin__", "object"), ("builtins", "object")}

    def find_class(self, module: str, name: str) -> Any:
        if (module, name) not in self._ALLOWED:
            raise pickle.UnpicklingError(f"refusing to unpickle {module}.{name}")
        module = {"copy_reg": "copyreg", "__builtin__": "builtins",
                  "numpy.core.multiarray": "numpy._core.multiarray"}.get(module, module)
        return super().find_class(module, name)


class _Inert:
    """Stands in for any class a checkpoint names outside the tensor machinery; keeps nothing, runs nothing."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        pass

    def __setstate__(self, state: Any) -> None:
        pass

    def __call__(self, *args: Any, **kwargs: Any) -> "_Inert":
        return _Inert()

    def __setitem__(self, key: Any, value: Any) -> None:  # dict subclasses (SETITEMS)
        pass

    def append(self, value: Any) -> None:  # list subclasses (APPENDS)
        pass

    def extend(self, values: Any) -> None:
        pass


class _CheckpointUnpickler(pickle.Unpickler):
    """torch checkpoint unpickler: torch's tensor rebuilders and plain containers load, anything else is inert."""

    _BUILTINS = {("collections", "OrderedDict"), ("builtins", "set"), ("builtins", "frozenset"),
                 ("builtins", "slice"), ("builtins", "complex")}

    def find_class(self, module: str, name: str) -> Any:
        if module in ("torch._utils", "torch._tensor") and name.startswith("_rebuild"):
            return super().find_class(module, name)
        if module == "torch" and (name.endswith("Storage") or name in ("Size", "device", "dtype")
                                  or isinstance(getattr(torch, name, None), torch.dtype)):
            return super().find_class(module, name)
        if (module, name) in self._BUILTINS:
            return super().find_class(module, name)
        return _Inert


class _checkpoint_pickle:  # noqa: N801 - a stand-in for the ``pickle`` module, as torch.load's pickle_module
    Unpickler = _CheckpointUnpickler
    load = staticmethod(lambda fh, **kw: _CheckpointUnpickler(fh, **kw).load())
    loads = staticmethod(lambda data, **kw: _CheckpointUnpickler(io.BytesIO(data), **kw).load())
    __name__ = "ringcap_checkpoint_pickle"
