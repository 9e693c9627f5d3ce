"""The fit's result, :class:`SMPLFit`, and its Parquet table.

Arrow table of :meth:`SMPLFit.to_table` (``kind = "smpl_fit"``), one row per frame and person the fit covers
(persons absent from a frame have no row). Columns, units and metadata keys: the contract
(:func:`ringcap.io.tables.smpl_fit_schema`, documented in docs/formats.md, generated from it).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pyarrow as pa

from ringcap.errors import StageError
from ringcap.io import tables
from ringcap.io.ground_truth import fixed_list_to_numpy
from ringcap.joints import COCO17, SMPL24

KIND = "smpl_fit"


def _fixed(values: np.ndarray, width: int, dtype: pa.DataType) -> pa.FixedSizeListArray:
    return pa.FixedSizeListArray.from_arrays(pa.array(np.ascontiguousarray(values).reshape(-1), dtype), width)


@dataclass(frozen=True, eq=False)
class SMPLFit:
    """SMPL parameters of every person of a bout on a dense frame grid; NaN where a person is absent.

    frame (T,) int64; person_id (P,) int64; betas (P, S); global_orient (T, P, 3) rad; body_pose (T, P, 23, 3) rad;
    transl (T, P, 3) m; joints_smpl24 (T, P, 24, 3) m; joints_coco17 (T, P, 17, 3) m (world, Z up).
    loss_terms (from :func:`ringcap.fit.fit_bout`, not in the table): pass (``shape``/``pose``) -> stage name ->
    (P, len(ringcap.fit.optimise.TERMS)) each person's weighted loss terms at the end of that stage.
    role (P,) each person's role from the triangulation ('boxer', 'referee', 'other'), None where not assigned.
    """

    frame: np.ndarray
    person_id: np.ndarray
    betas: np.ndarray
    global_orient: np.ndarray
    body_pose: np.ndarray
    transl: np.ndarray
    joints_smpl24: np.ndarray
    joints_coco17: np.ndarray
    loss_terms: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    role: tuple[str, ...] | None = None

    @property
    def present(self) -> np.ndarray:
        """(T, P) bool: the person is fitted in that frame."""
        return np.isfinite(self.transl).all(axis=-1)

    def to_table(self) -> pa.Table:
        """One row per (frame, person) present; schema :func:`ringcap.io.tables.smpl_fit_schema`."""
        ti, pi = np.nonzero(self.present)
        s = self.betas.shape[1]
        columns = {
            "frame": pa.array(self.frame[ti].astype(np.int32)),
            "person_id": pa.array(self.person_id[pi].astype(np.int32)),
            "betas": _fixed(self.betas[pi].astype(np.float32), s, pa.float32()),
            "global_orient": _fixed(self.global_orient[ti, pi].astype(np.float32), 3, pa.float32()),
            "body_pose": _fixed(self.body_pose[ti, pi].astype(np.float32), 69, pa.float32()),
            "transl": _fixed(self.transl[ti, pi].astype(np.float64), 3, pa.float64()),
            "joints_smpl24_m": _fixed(self.joints_smpl24[ti, pi].astype(np.float32), 72, pa.float32()),
            "joints_coco17_m": _fixed(self.joints_coco17[ti, pi].astype(np.float32), 51, pa.float32()),
        }
        schema = tables.smpl_fit_schema(s)
        table = pa.Table.from_arrays([columns[name] for name in schema.names], schema=schema)
        if self.role is None:
            return table
        return tables.with_role_column(table, dict(zip(self.person_id.tolist(), self.role)))

    @staticmethod
    def table_metadata(body_model: str) -> dict[str, Any]:
        """Metadata for :func:`ringcap.io.parquet.write_table` next to :meth:`to_table`."""
        return {"joint_names": list(SMPL24), "coco17": list(COCO17), "body_model": body_model,
                "units": {"global_orient": "rad", "body_pose": "rad", "transl": "m", "joints_smpl24_m": "m",
                          "joints_coco17_m": "m"}}

    @classmethod
    def from_table(cls, table: pa.Table) -> "SMPLFit":
        """Inverse of :meth:`to_table` (float32 columns come back as float64); frames dense from first to last."""
        missing = [c for c in tables.SMPL_FIT_SCHEMA.names if c not in table.column_names]
        if missing:
            raise StageError(f"smpl_fit table lacks columns {missing}")
        if table.num_rows == 0:
            raise StageError("smpl_fit table has no rows")
        frame_rows = table["frame"].to_numpy().astype(np.int64)
        person_rows = table["person_id"].to_numpy().astype(np.int64)
        frames = np.arange(frame_rows.min(), frame_rows.max() + 1)
        persons = np.unique(person_rows)
        ti, pi = frame_rows - frames[0], np.searchsorted(persons, person_rows)
        n_betas = table.schema.field("betas").type.list_size

        def grid(column: str, shape: tuple[int, ...]) -> np.ndarray:
            out = np.full((len(frames), len(persons)) + shape, np.nan)
            out[ti, pi] = fixed_list_to_numpy(table[column], (int(np.prod(shape)),)).reshape((-1,) + shape)
            return out

        betas = np.zeros((len(persons), n_betas))
        betas[pi] = fixed_list_to_numpy(table["betas"], (n_betas,))
        role = None
        if "role" in table.column_names:
            first = np.unique(pi, return_index=True)[1]
            role = tuple(str(r) for r in np.asarray(table["role"].to_pylist(), dtype=object)[first])
        return cls(frames, persons, betas, grid("global_orient", (3,)), grid("body_pose", (23, 3)),
                   grid("transl", (3,)), grid("joints_smpl24_m", (24, 3)), grid("joints_coco17_m", (17, 3)),
                   role=role)


def read_smpl_fit(path: str | os.PathLike[str]) -> SMPLFit:
    """A ``smpl_fit`` Parquet file -> :class:`SMPLFit` (:func:`ringcap.io.tables.read` checks kind and columns);
    :class:`StageError` naming the file otherwise."""
    table, _ = tables.read(path, KIND)
    try:
        return SMPLFit.from_table(table)
    except StageError as exc:
        raise StageError(f"{os.fspath(path)!r}: {exc}") from exc
