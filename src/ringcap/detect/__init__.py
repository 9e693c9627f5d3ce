"""Person detection with ONNX exports of the YOLOX, RTMDet (mmdeploy) and YOLOv8 families (see
:mod:`ringcap.detect.detector`, :mod:`ringcap.detect.families`)."""

from ringcap.detect.detector import (Detector, DetectorSettings, decode_grid, finish_boxes, letterbox,
                                     postprocess)
from ringcap.detect.families import FAMILIES, detect_family
from ringcap.detect.runtime import ModelIO, model_io, open_session, resolve_model_path

__all__ = ["Detector", "DetectorSettings", "FAMILIES", "ModelIO", "decode_grid", "detect_family", "finish_boxes",
           "letterbox", "model_io", "postprocess", "open_session", "resolve_model_path"]
