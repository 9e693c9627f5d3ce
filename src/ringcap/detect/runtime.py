"""onnxruntime sessions for the detector and the pose model: providers and threads from the settings."""

from __future__ import annotations

import os
from typing import Sequence

import onnxruntime as ort

from ringcap.errors import StageError
from ringcap.models import resolve_model_path


def open_session(path: str | os.PathLike[str], providers: Sequence[str] = ("CUDAExecutionProvider",
                 "CPUExecutionProvider"), intra_op_threads: int = 0) -> ort.InferenceSession:
    """An InferenceSession on the first available of ``providers`` (in order; CPU is always appended).

    ``intra_op_threads`` 0 lets onnxruntime choose (all cores); set it to the job's thread count on shared nodes.
    """
    model = resolve_model_path(os.fspath(path))
    available = set(ort.get_available_providers())
    chosen = [p for p in providers if p in available]
    if "CPUExecutionProvider" not in chosen:
        chosen.append("CPUExecutionProvider")
    options = ort.SessionOptions()
    options.intra_op_num_threads = int(intra_op_threads)
    options.inter_op_num_threads = 1
    options.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    try:
        return ort.InferenceSession(str(model), sess_options=options, providers=chosen)
    except Exception as exc:  # onnxruntime raises its own untyped exceptions for bad files
        raise StageError(f"cannot load ONNX model {str(model)!r}: {exc}") from exc


def input_hw(session: ort.InferenceSession, default_hw: tuple[int, int]) -> tuple[int, int]:
    """(height, width) px of the session's NCHW image input when static, else ``default_hw``."""
    shape = session.get_inputs()[0].shape
    if len(shape) == 4 and isinstance(shape[2], int) and isinstance(shape[3], int):
        return int(shape[2]), int(shape[3])
    return default_hw
