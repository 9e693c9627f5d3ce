"""The demo models: networks (:mod:`ringcap.models.nets`), training data from synthetic bouts
(:mod:`ringcap.models.data`), training scripts (``python -m ringcap.models.train_detector`` / ``train_pose``) and
the shipped ONNX files in ``assets/`` (see ``assets/PROVENANCE.md``). At stage time only :func:`resolve_model_path`
(which finds a configured model) and the ONNX files are used."""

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
