"""The shipped models: the demo's ONNX files in ``assets/`` (see ``assets/PROVENANCE.md``), MediaPipe BlazePose's
``.tflite`` files that ``envs/setup.sh`` extracts from PyPI's mediapipe wheel into the environment's
``share/ringcap/models/`` (:mod:`ringcap.models.blazepose`), and :func:`resolve_model_path`, which finds a
configured model. The tools that trained them live in
:mod:`ringcap.training` (``python -m ringcap.training.train_detector`` / ``train_pose``); this package imports no
other ringcap stage, so :mod:`ringcap.detect` and :mod:`ringcap.pose2d` can use it without a cycle."""

import sys
from pathlib import Path

from ringcap.errors import ConfigError

SHIPPED_MODELS = Path(__file__).resolve().parent / "assets"
# setup's third-party models (BlazePose), by name relative to this directory: mediapipe/pose_detection.tflite
INSTALLED_MODELS = Path(sys.prefix) / "share" / "ringcap" / "models"


def resolve_model_path(path: str) -> Path:
    """A model path from the settings: absolute, relative to the working directory, or the name of a shipped asset
    (``assets/``) or of a model setup installed (``share/ringcap/models/`` of the environment)."""
    candidate = Path(path)
    if candidate.is_file():
        return candidate
    for root in (SHIPPED_MODELS, INSTALLED_MODELS):
        if (root / path).is_file():
            return root / path
    raise ConfigError(f"model {path!r} not found (neither a file nor a shipped model in {SHIPPED_MODELS} or "
                      f"{INSTALLED_MODELS}; envs/setup.sh installs the BlazePose files)")
