"""Read body model files: the shipped ringcap model, official SMPL ``.pkl`` (without chumpy) and ``.npz``.

Official SMPL ``.pkl`` files pickle ``chumpy`` objects and ``scipy.sparse`` matrices. They are read with a
restricted unpickler: chumpy classes become a shim that keeps only their array, and anything outside numpy,
scipy.sparse and a few builtins is refused, so loading a model file cannot run arbitrary code.
"""

from __future__ import annotations

import os
import pickle
import warnings
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from ringcap.body.data import BodyModelData, make_body_model_data
from ringcap.body.keypoint_tables import load_keypoint_regressor
from ringcap.body.regressors import coco_regressor_for_smpl_topology
from ringcap.errors import ConfigError

GENDERS = ("neutral", "male", "female")
SHIPPED_MODEL = "ringcap_anny_neutral.npz"
SMPL_KEYS = ("v_template", "shapedirs", "J_regressor", "weights", "kintree_table", "f")

# Classes a SMPL pickle may name besides chumpy's; everything else is refused.
_ALLOWED_CLASSES = {
    ("numpy", "ndarray"), ("numpy", "dtype"), ("numpy.core.multiarray", "_reconstruct"),
    ("numpy._core.multiarray", "_reconstruct"), ("numpy.core.multiarray", "scalar"),
    ("numpy._core.multiarray", "scalar"), ("scipy.sparse.csc", "csc_matrix"), ("scipy.sparse._csc", "csc_matrix"),
    ("scipy.sparse.csr", "csr_matrix"), ("scipy.sparse._csr", "csr_matrix"), ("copy_reg", "_reconstructor"),
    ("copyreg", "_reconstructor"), ("__builtin__", "object"), ("builtins", "object"),
    ("_codecs", "encode"),  # how protocol-2 pickles written by Python 3 carry bytes
}
# Legacy module names in Python 2 pickles.
_RENAMED_MODULES = {"copy_reg": "copyreg", "__builtin__": "builtins",
                    "numpy.core.multiarray": "numpy._core.multiarray", "scipy.sparse.csc": "scipy.sparse",
                    "scipy.sparse._csc": "scipy.sparse", "scipy.sparse.csr": "scipy.sparse",
                    "scipy.sparse._csr": "scipy.sparse"}


def default_body_model_path() -> Path:
    """Path of the shipped ringcap body model (neutral, SMPL layout, built from anny; see assets/PROVENANCE.md)."""
    return Path(__file__).resolve().parent / "assets" / SHIPPED_MODEL


def load_body_model(
    path: str | os.PathLike[str] | None = None,
    gender: str = "neutral",
    keypoint_regressor: str | os.PathLike[str] | None = None,
) -> BodyModelData:
    """Load a body model in SMPL layout.

    Args:
        path: None for the shipped ringcap model (neutral only); a ringcap or official SMPL ``.npz``; an official
            SMPL ``.pkl`` (chumpy not needed); or a directory holding ``SMPL_{GENDER}.pkl|.npz`` (also looked for
            in ``<dir>/smpl/`` and as the original ``basicmodel_{m,f,neutral}_lbs_*.pkl`` names).
        gender: ``"neutral"``, ``"male"`` or ``"female"``; picks the file in a directory, labels a single file.
        keypoint_regressor: None keeps the model's own COCO17 regressor (the file's ``coco_regressor``, or SMPL's
            joints and face vertices); else a ``.npy`` / ``.npz`` table of the detector's keypoints as vertex
            combinations, (17, V) COCO17 or (25, V) OpenPose BODY_25 (:mod:`ringcap.body.keypoint_tables`), which
            replaces it.

    Raises:
        ConfigError: unknown gender, missing or unreadable file, inconsistent arrays, or a bad keypoint table (the
            message names the file).
    """
    gender = gender.lower()
    if gender not in GENDERS:
        raise ConfigError(f"body model gender {gender!r}: expected one of {GENDERS}")
    if path is None:
        if gender != "neutral":
            raise ConfigError(f"the shipped ringcap body model is neutral only (asked for {gender!r}); "
                              "pass the path of an official SMPL file or directory for gendered models")
        path = default_body_model_path()
    path = Path(path)
    if path.is_dir():
        path = _find_in_directory(path, gender)
    if not path.is_file():
        raise ConfigError(f"body model file {path} does not exist")
    if path.suffix == ".pkl":
        raw = _read_smpl_pickle(path)
    elif path.suffix == ".npz":
        raw = _read_npz(path)
    else:
        raise ConfigError(f"body model file {path}: expected .pkl or .npz")
    data = _to_body_model_data(raw, path, gender)
    if keypoint_regressor is None:
        return data
    table = load_keypoint_regressor(keypoint_regressor, data.num_vertices, rest_vertices=data.v_template)
    data = replace(data, coco_regressor=table)
    data.validate()
    return data


def _find_in_directory(directory: Path, gender: str) -> Path:
    short = {"neutral": "neutral", "male": "m", "female": "f"}[gender]
    for folder in (directory, directory / "smpl"):
        for ext in (".npz", ".pkl"):
            candidate = folder / f"SMPL_{gender.upper()}{ext}"
            if candidate.is_file():
                return candidate
        legacy = sorted(folder.glob(f"[bB]asic[mM]odel_{short}_lbs_*.pkl"))
        if legacy:
            return legacy[-1]
    raise ConfigError(f"no SMPL_{gender.upper()}.pkl/.npz (or basicmodel_{short}_lbs_*.pkl) in {directory} "
                      f"or {directory / 'smpl'}")


def _read_npz(path: Path) -> dict[str, Any]:
    try:
        with np.load(path, allow_pickle=False) as npz:
            return {key: npz[key] for key in npz.files}
    except ValueError as exc:  # object arrays (e.g. some SMPL-X exports) need pickle: refuse, name the cause
        raise ConfigError(f"body model file {path}: unreadable without pickle ({exc})") from exc
    except (OSError, EOFError) as exc:
        raise ConfigError(f"body model file {path}: not a readable .npz ({exc})") from exc


class _ChumpyShim:
    """Stands in for chumpy's Ch / Select / reordering objects: keeps the array they wrap."""

    array: np.ndarray

    def __setstate__(self, state: Any) -> None:
        if isinstance(state, dict) and "x" in state:  # ch.Ch: the free variable holds the values
            self.array = np.asarray(state["x"])
        elif isinstance(state, dict) and "a" in state and "idxs" in state:  # a selection of another Ch
            source = state["a"]
            values = source.array if isinstance(source, _ChumpyShim) else np.asarray(source)
            self.array = values.reshape(-1)[np.asarray(state["idxs"], dtype=np.int64)]
            if "preferred_shape" in state:
                self.array = self.array.reshape(tuple(state["preferred_shape"]))
        else:
            raise pickle.UnpicklingError("unsupported chumpy object state (expected 'x' or 'a' + 'idxs')")


class _RestrictedSmplUnpickler(pickle.Unpickler):
    def find_class(self, module: str, name: str) -> Any:
        if module == "chumpy" or module.startswith("chumpy."):
            return _ChumpyShim
        if (module, name) not in _ALLOWED_CLASSES:
            raise pickle.UnpicklingError(f"refusing to load {module}.{name} from a body model file")
        return super().find_class(_RENAMED_MODULES.get(module, module), name)


def _read_smpl_pickle(path: Path) -> dict[str, Any]:
    try:
        with open(path, "rb") as fh, warnings.catch_warnings():
            # Python 2 pickles pass dtype(align=0); numpy 2 warns about the int but reads it right.
            warnings.filterwarnings("ignore", message=r"dtype\(\): align should be passed")
            raw = _RestrictedSmplUnpickler(fh, encoding="latin1").load()
    except (pickle.UnpicklingError, EOFError, AttributeError, ImportError, ValueError) as exc:
        raise ConfigError(f"body model file {path}: not a readable SMPL pickle ({exc})") from exc
    if not isinstance(raw, dict):
        raise ConfigError(f"body model file {path}: expected a pickled dict, got {type(raw).__name__}")
    return {key: value.array if isinstance(value, _ChumpyShim) else value for key, value in raw.items()}


def _to_body_model_data(raw: dict[str, Any], path: Path, gender: str) -> BodyModelData:
    missing = [key for key in SMPL_KEYS if key not in raw]
    if missing:
        raise ConfigError(f"body model file {path}: missing {missing}")
    if "coco_regressor" in raw:
        coco = raw["coco_regressor"]
    else:
        coco = coco_regressor_for_smpl_topology(raw["J_regressor"], int(np.asarray(raw["v_template"]).shape[0]),
                                                source=str(path))
    name = str(raw["name"]) if "name" in raw else path.stem
    stored_gender = str(raw["gender"]) if "gender" in raw else gender
    return make_body_model_data(
        v_template=raw["v_template"], shapedirs=raw["shapedirs"], posedirs=raw.get("posedirs"),
        J_regressor=raw["J_regressor"], weights=raw["weights"], kintree_table=raw["kintree_table"],
        faces=raw["f"], coco_regressor=coco, name=name, gender=stored_gender,
    )
