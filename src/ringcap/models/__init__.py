"""The shipped demo models: the ONNX files in ``assets/`` (see ``assets/PROVENANCE.md``) and
:func:`resolve_model_path`, which finds a configured model. The tools that trained them live in
:mod:`ringcap.training` (``python -m ringcap.training.train_detector`` / ``train_pose``); this package imports no
other ringcap stage, so :mod:`ringcap.detect` and :mod:`ringcap.pose2d` can use it without a cycle."""

from pathlib import Path

from ringcap.errors import ConfigError

SHIPPED_MODELS = Path(__file__).resolve().parent / "assets"


def resolve_model_path(path: str) -> Path:
    """A model path from the settings: absolute, relative to the working directory, or a shipped asset name."""
    candidate = Path(path)
    if candidate.is_file():
        return candidate
    shipped = SHIPPED_MODELS / path
    if shipped.is_file():
        return shipped
    raise ConfigError(f"ONNX model {path!r} not found (neither a file nor a shipped asset in {SHIPPED_MODELS})")
