"""onnxruntime sessions for the detector and the pose model, and what their graphs say about their I/O.

:func:`model_io` reads the image input (size, NCHW or NHWC layout) and the outputs (names, shapes; a dynamic axis
is its symbolic name or None) of an open session, so that each model family is recognised from its graph.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
import onnxruntime as ort

from ringcap.errors import StageError
from ringcap.models import resolve_model_path

Dim = int | str | None  # a static size, or a dynamic axis (its symbolic name, or None)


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


@dataclass(frozen=True)
class ModelIO:
    """The I/O of an ONNX image model as its graph declares it."""

    path: str
    input_name: str
    input_shape: tuple[Dim, ...]
    layout: str  # "nchw" or "nhwc"
    outputs: tuple[tuple[str, tuple[Dim, ...]], ...]  # (name, shape) in graph order

    def input_hw(self, default_hw: tuple[int, int]) -> tuple[int, int]:
        """(height, width) px of the image input when static, else ``default_hw``."""
        h, w = self.input_shape[1:3] if self.layout == "nhwc" else self.input_shape[2:4]
        return (h, w) if isinstance(h, int) and isinstance(w, int) else default_hw

    @property
    def fixed_batch(self) -> int | None:
        """The batch size of a static-batch export, else None."""
        b = self.input_shape[0]
        return b if isinstance(b, int) else None

    def describe_outputs(self) -> str:
        """``name (1, N, 85), ...`` with dynamic axes by name (``?`` when unnamed)."""
        return ", ".join(f"{name} ({', '.join('?' if d is None else str(d) for d in shape)})"
                         for name, shape in self.outputs)

    def to_input(self, blob_nchw: np.ndarray) -> np.ndarray:
        """(B, 3, H, W) float32 -> the model's layout (a contiguous NHWC copy for an NHWC model)."""
        return np.ascontiguousarray(blob_nchw.transpose(0, 2, 3, 1)) if self.layout == "nhwc" else blob_nchw


def _dims(shape: Sequence[object]) -> tuple[Dim, ...]:
    return tuple(d if isinstance(d, (int, str)) else None for d in shape)


def model_io(session: ort.InferenceSession, path: str, role: str) -> ModelIO:
    """The I/O of ``session`` (``role``: "detector" or "pose model", for messages). Its first input must be a
    float image batch of rank 4 with 3 channels, either NCHW (``(B, 3, H, W)``) or NHWC (``(B, H, W, 3)``)."""
    inp = session.get_inputs()[0]
    shape = _dims(inp.shape)
    outputs = tuple((o.name, _dims(o.shape)) for o in session.get_outputs())
    if len(shape) == 4 and shape[1] == 3:
        layout = "nchw"
    elif len(shape) == 4 and shape[3] == 3:
        layout = "nhwc"
    elif len(shape) == 4 and not isinstance(shape[1], int) and not isinstance(shape[3], int):
        layout = "nchw"  # channels dynamic too: the common export
    else:
        raise StageError(f"{role} {path!r}: input {inp.name!r} has shape {list(shape)}; ringcap reads an image "
                         "batch (B, 3, H, W) (NCHW) or (B, H, W, 3) (NHWC)")
    if "float" not in inp.type:
        raise StageError(f"{role} {path!r}: input {inp.name!r} is {inp.type}; ringcap feeds float32 images")
    return ModelIO(path, inp.name, shape, layout, outputs)


def input_hw(session: ort.InferenceSession, default_hw: tuple[int, int]) -> tuple[int, int]:
    """(height, width) px of the session's image input (NCHW or NHWC) when static, else ``default_hw``."""
    return model_io(session, "", "model").input_hw(default_hw)


def choose_family(io: ModelIO, family: str, families: Sequence[str], fits: Callable[[ModelIO, str], bool],
                  role: str, kind: str, config_key: str, layouts_read: str) -> str:
    """The family of a model's graph: ``family`` checked against its outputs by ``fits``, or the first of
    ``families`` that fits for ``"auto"``. An unknown signature raises :class:`StageError` naming the ``role``'s
    file, its outputs, the ``kind`` of layout wanted, the layouts ringcap reads and the config key of the family."""
    candidates = tuple(families) if family == "auto" else (family,)
    found = [f for f in candidates if fits(io, f)]
    if not found:
        wanted = f"a known {kind} layout" if family == "auto" else f"the {family} layout"
        raise StageError(f"{role} {io.path!r} has outputs {io.describe_outputs()}: not {wanted}. ringcap reads "
                         f"{layouts_read} (set {config_key})")
    return found[0]
