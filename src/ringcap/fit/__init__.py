"""SMPL kinematic fitting (the poster's "Kinematics Optimization"): LBFGS over shape, pose and translation.

``fit_bout`` is the door; ``fit_metrics`` scores a fit against ground truth, ``fit_diagnostics`` against its own
evidence (per person, joint, camera, frame and loss term). Settings: :class:`FitSettings`.
Priors: :func:`load_priors` (SMPLify's GMM and VPoser v2 by path, or the shipped ones trained on the synthetic
boxing repertoire).
"""

from ringcap.fit.diagnostics import fit_diagnostics
from ringcap.fit.metrics import fit_metrics
from ringcap.fit.priors import GaussianMixturePrior, Priors, VPoser, load_gmm, load_priors, load_vposer
from ringcap.fit.result import SMPLFit
from ringcap.fit.settings import FitSettings, FitStage, LossWeights
from ringcap.fit.stage import fit_bout

__all__ = [
    "FitSettings", "FitStage", "GaussianMixturePrior", "LossWeights", "Priors", "SMPLFit", "VPoser", "fit_bout",
    "fit_diagnostics", "fit_metrics", "load_gmm", "load_priors", "load_vposer",
]
