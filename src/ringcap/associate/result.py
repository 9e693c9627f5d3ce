"""The association result: which 2D detection belongs to which global person, and its Parquet table.

Parquet table ``kind = "association"``, one row per associated detection; detections not in the table were
rejected (distractors, strays). Columns, units and metadata keys: the contract
(:data:`ringcap.io.tables.ASSOCIATION_SCHEMA`, documented in docs/formats.md, generated from it).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np
import pyarrow as pa

from ringcap.errors import StageError
from ringcap.io import tables
from ringcap.io.tables import ASSOCIATION_SCHEMA

KIND = "association"

SCHEMA = ASSOCIATION_SCHEMA  # the contract's (ringcap.io.tables)

_FIELDS = ("frame", "person_id", "camera", "row", "track_id", "n_views", "epipolar_error_px", "reprojection_error_px")
_DTYPES = (np.int64, np.int64, str, np.int64, np.int64, np.int64, np.float32, np.float32)


@dataclass(frozen=True, eq=False)
class Association:
    """(M,) arrays, one entry per associated detection, sorted by (frame, person_id, camera). Read-only."""

    frame: np.ndarray
    person_id: np.ndarray
    camera: np.ndarray
    row: np.ndarray
    track_id: np.ndarray
    n_views: np.ndarray
    epipolar_error_px: np.ndarray
    reprojection_error_px: np.ndarray

    def __post_init__(self) -> None:
        n = np.asarray(self.frame).reshape(-1).shape[0]
        for name, dtype in zip(_FIELDS, _DTYPES):
            value: np.ndarray = np.array(getattr(self, name), dtype=dtype).reshape(-1)
            if value.shape != (n,):
                raise ValueError(f"Association.{name} has shape {value.shape}, expected ({n},)")
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    def __len__(self) -> int:
        return int(self.frame.shape[0])

    @property
    def n_persons(self) -> int:
        return int(self.person_id.max()) + 1 if len(self) else 0

    def select(self, mask: np.ndarray) -> "Association":
        return Association(*(getattr(self, f)[mask] for f in _FIELDS))

    def for_person(self, person_id: int) -> "Association":
        return self.select(self.person_id == person_id)

    def to_table(self) -> pa.Table:
        cols: list[pa.Array] = []
        for field, name in zip(SCHEMA, _FIELDS):
            values = getattr(self, name)
            if name == "camera":
                cols.append(pa.array(values.astype(object), pa.string()).dictionary_encode())
            else:
                cols.append(pa.array(values.astype(field.type.to_pandas_dtype()), field.type))
        return pa.Table.from_arrays(cols, schema=SCHEMA)

    @classmethod
    def from_table(cls, table: pa.Table) -> "Association":
        missing = [n for n in _FIELDS if n not in table.column_names]
        if missing:
            raise StageError(f"association table lacks columns {missing}")
        values = {n: table.column(n).to_numpy(zero_copy_only=False) for n in _FIELDS if n != "camera"}
        camera = table.column("camera").cast(pa.string()).to_numpy(zero_copy_only=False)
        return cls(camera=np.asarray(camera, dtype=str) if len(table) else np.zeros(0, str), **values)


def write_association(assoc: Association, path: str | os.PathLike[str],
                      extra_meta: Mapping[str, Any] | None = None) -> None:
    """Write ``assoc`` to Parquet atomically; ``extra_meta`` (bout, config hash, ...) joins the metadata."""
    tables.write(assoc.to_table(), path, KIND, {"units": {"epipolar_error_px": "px"}, **(extra_meta or {})})


def read_association(path: str | os.PathLike[str]) -> Association:
    """Read an ``association`` table (:func:`ringcap.io.tables.read`); raises :class:`StageError` naming the file."""
    table, _ = tables.read(path, KIND)
    try:
        return Association.from_table(table)
    except StageError as exc:
        raise StageError(f"{os.fspath(path)!r}: {exc}") from exc
