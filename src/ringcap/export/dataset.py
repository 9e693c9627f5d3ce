"""The assembled dataset: a table-first, hive-partitioned Parquet tree under ``results/dataset/`` and its card.

Layout (one directory per table kind, then hive partitions; the index, manifest and card sit beside the table
directories, never inside them)::

    results/dataset/<kind>/bout=<bout>/camset=<camset>/part-0.parquet
    results/dataset/index.html, manifest.json, README.md

Each file is written by its own job, atomically (:func:`ringcap.io.tables.write`), so a change to one bout
rewrites only that bout's files. ``results/dataset/<kind>`` reads as it is with ``pyarrow.dataset.dataset(...,
partitioning="hive")``, DuckDB's ``read_parquet('.../<kind>/**/*.parquet', hive_partitioning=true)`` and Polars'
``scan_parquet(..., hive_partitioning=True)``; :func:`open_dataset_table` does the first with the partition columns
typed as strings (so a bout named "01" stays "01").
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import pyarrow as pa
import pyarrow.dataset as ds
import pyarrow.parquet as pq

from ringcap.errors import StageError
from ringcap.io import tables
from ringcap.io.parquet import METADATA_KEY, read_metadata, with_metadata
from ringcap.io.tables import DATASET_KINDS, TABLES

PARTITIONING = ds.partitioning(pa.schema([("bout", pa.string()), ("camset", pa.string())]), flavor="hive")
PART_FILE = "part-0.parquet"
# Keys that describe one stage file rather than the partition (dropped from the partition's copy).
PER_FILE_KEYS = ("camera",)
# Tables whose frames count as the bout x camera set's frames (the timeline the dataset covers).
FRAME_KINDS = ("keypoints2d", "association", "joints3d", "smpl_fit", "physics")


def partition_path(root: str | os.PathLike[str], kind: str, bout: str, camset: str) -> Path:
    """The file of one table kind of one bout x camera set under the dataset ``root``."""
    tables.spec(kind)
    return Path(root) / kind / f"bout={bout}" / f"camset={camset}" / PART_FILE


def partition_pattern(root: str = "results/dataset") -> str:
    """:func:`partition_path` as a Snakemake output pattern (wildcards ``table``, ``bout``, ``camset``)."""
    return f"{root}/{{table}}/bout={{bout}}/camset={{camset}}/{PART_FILE}"


def dataset_kinds(*, fit: bool, physics: bool, ground_truth: bool) -> list[str]:
    """The dataset's table kinds that exist for one bout x camera set: the 2D and 3D stages' always, ``smpl_fit``
    where the fit runs, ``physics`` where it runs, ``gt_smpl`` and ``gt_joints3d`` where the bout has ground truth."""
    return (["keypoints2d", "association", "joints3d"] + (["smpl_fit"] if fit else [])
            + (["physics"] if physics else []) + (["gt_smpl", "gt_joints3d"] if ground_truth else []))


def stage_sources(kind: str, bout: str, camset: str, cameras: Sequence[str],
                  ground_truth_dir: str | os.PathLike[str] | None) -> list[str]:
    """The workflow's stage files (relative to its working directory) that one dataset table is made of: the camera
    set's per-camera files, in camera-set order, for ``keypoints2d``; one file otherwise."""
    if kind.startswith("gt_"):
        if not ground_truth_dir:
            raise StageError(f"bout {bout!r} has no ground truth, so no {kind!r} table")
        return [str(Path(ground_truth_dir) / {"gt_smpl": "smpl.parquet", "gt_joints3d": "joints3d.parquet"}[kind])]
    if kind == "keypoints2d":
        return [f"results/keypoints2d/{bout}/{camera}.parquet" for camera in cameras]
    stage_dir = {"association": "associate", "joints3d": "triangulate", "smpl_fit": "fit", "physics": "physics"}
    if kind not in stage_dir:
        raise StageError(f"table kind {kind!r} is not one of the dataset's: {', '.join(DATASET_KINDS)}")
    return [f"results/{stage_dir[kind]}/{bout}/{camset}.parquet"]


def partition_metadata(metadata: Mapping[str, Any], fill: Mapping[str, Any]) -> dict[str, Any]:
    """A stage table's metadata for its dataset copy: its own, plus ``fill`` for the keys it lacks (bout, camset,
    cameras, fps, config hash: facts the export knows), minus per-file keys (``camera``)."""
    kind = metadata.get("kind")
    if kind not in TABLES or not TABLES[kind].in_dataset:
        raise StageError(f"table of kind {kind!r} cannot join the dataset; its kinds: {', '.join(DATASET_KINDS)}")
    merged = {k: v for k, v in metadata.items() if k not in PER_FILE_KEYS}
    for key in TABLES[kind].required_metadata:
        if key not in merged and key in fill:
            merged[key] = fill[key]
    return merged


def partition_table(kind: str, paths: Sequence[str | os.PathLike[str]], fill: Mapping[str, Any],
                    config_hash: str | None = None) -> tuple[pa.Table, dict[str, Any]]:
    """Read the stage files of one dataset table: several only for ``keypoints2d`` (the camera set's per-camera
    files, concatenated in the given order, which the association's ``row`` indexes).

    ``fill`` completes missing required metadata (bout, camset, cameras, fps); ``config_hash`` is supplied for stage
    files written without one. Returns (table, metadata for :func:`write_partition_table`).
    """
    if not paths:
        raise StageError(f"no stage file given for the {kind!r} table")
    parts = [tables.read(p, kind) for p in paths]
    table = pa.concat_tables([t for t, _ in parts]) if len(parts) > 1 else parts[0][0]
    first = {"kind": kind, **parts[0][1]}
    extra = dict(fill)
    if config_hash is not None:
        extra["config_hash"] = config_hash
    return table, partition_metadata(first, extra)


def write_partition_table(path: str | os.PathLike[str], kind: str, table: pa.Table,
                          metadata: Mapping[str, Any]) -> Path:
    """Write one dataset file atomically after checking table and metadata against the kind's contract
    (:func:`ringcap.io.tables.schema_problems`): a file is complete and valid or absent."""
    if metadata.get("kind", kind) != kind:
        raise StageError(f"table given as {kind!r} is a {metadata.get('kind')!r} table")
    final = with_metadata(table, kind=kind, extra=metadata).schema
    problems = tables.schema_problems(final, json.loads(final.metadata[METADATA_KEY]), tables.spec(kind))
    if problems:
        raise StageError(f"{os.fspath(path)}: not a valid {kind!r} table: " + "; ".join(problems))
    tables.write(table, path, kind, metadata)
    return Path(path)


def open_dataset_table(root: str | os.PathLike[str], kind: str) -> ds.Dataset:
    """All partitions of ``<root>/<kind>`` as one ``pyarrow.dataset`` (adds string columns ``bout``, ``camset``)."""
    tables.spec(kind)
    base = Path(root) / kind
    if not any(base.glob(f"bout=*/camset=*/{PART_FILE}")):
        raise StageError(f"no {kind!r} table under {os.fspath(root)!r}")
    return ds.dataset(str(base), format="parquet", partitioning=PARTITIONING)


def dataset_partitions(root: str | os.PathLike[str]) -> list[tuple[str, str]]:
    """Every (bout, camset) that has at least one table under the dataset ``root``, sorted."""
    pairs = set()
    for path in Path(root).glob(f"*/bout=*/camset=*/{PART_FILE}"):
        if path.parts[-4] in TABLES:
            pairs.add((path.parts[-3].removeprefix("bout="), path.parts[-2].removeprefix("camset=")))
    return sorted(pairs)


def partition_summary(root: str | os.PathLike[str], bout: str, camset: str) -> dict[str, Any]:
    """Rows per table, persons, frames and fps of one bout x camera set, from the Parquet footers and small columns.

    ``frames`` counts the distinct bout frames with a row in any of :data:`FRAME_KINDS` (a bout imported without
    videos has its frames here, not in an ingest probe); ``fps`` is the tables' metadata's.
    """
    rows: dict[str, int] = {}
    persons: set[int] = set()
    frames: set[int] = set()
    fps = None
    for kind in DATASET_KINDS:
        path = partition_path(root, kind, bout, camset)
        if not path.is_file():
            continue
        rows[kind] = pq.ParquetFile(path).metadata.num_rows
        fps = fps or read_metadata(path).get("fps")
        if kind in FRAME_KINDS:
            table = pq.read_table(path, columns=["frame"])
            frames |= set(table.column("frame").to_pylist())
        if kind in ("joints3d", "smpl_fit"):
            persons |= set(pq.read_table(path, columns=["person_id"]).column("person_id").to_pylist())
    return {"tables": rows, "persons": len(persons), "frames": len(frames), "fps": fps}


def dataset_card_markdown(manifest: Mapping[str, Any],
                          partitions: Iterable[tuple[str, str, Mapping[str, Any]]]) -> str:
    """The dataset card (README.md of ``results/dataset/``) from the manifest of :mod:`ringcap.qa.dataset` and
    each (bout, camset, :func:`partition_summary`)."""
    parts = list(partitions)
    kinds = sorted({k for _, _, s in parts for k in s["tables"]}, key=list(TABLES).index)
    status = {(e["bout"], e["camset"]): e for e in manifest.get("bouts", [])}
    hours = manifest.get("usable_hours", {})
    lines = [
        "# ringcap boxing motion dataset",
        "",
        "Multi-person 3D motion of boxing bouts reconstructed by ringcap from synchronized multi-view video (method: "
        "*Multi-person Physics-based Pose Estimation for Combat Sports*, Feiz, Labbé, Andrews). One directory per "
        "table, hive-partitioned by bout and camera set: `<table>/bout=<bout>/camset=<camset>/part-0.parquet`. "
        "Read a table as it is, e.g. `pyarrow.dataset.dataset(\"joints3d\", partitioning=\"hive\")`, DuckDB "
        "`read_parquet('joints3d/**/*.parquet', hive_partitioning=true)` or Polars "
        "`pl.scan_parquet('joints3d/**/*.parquet', hive_partitioning=True)`. Per-bout USD, AMASS `.npz` and TRC "
        "files are in `results/export/<bout>/<camset>/`.",
        "",
        f"**Totals:** {manifest.get('frames', 0)} frames, {manifest.get('hours', 0.0):.4f} hours in "
        f"{len(manifest.get('bouts', []))} bout x camera set(s): {manifest.get('ok', 0)} ok, "
        f"{manifest.get('warn', 0)} warn, {manifest.get('fail', 0)} fail (QA verdict), "
        f"{manifest.get('failed', 0)} failed (jobs).",
        "",
        f"**Usable hours:** {hours.get('ok', 0.0):.4f} (verdict ok), {hours.get('ok_warn', 0.0):.4f} (ok or warn).",
        "",
        "## Tables",
        "",
        "| table | what | one file covers |",
        "|---|---|---|",
        *[f"| `{k}` | {TABLES[k].title} | {TABLES[k].scope} |" for k in kinds],
        "",
        "Every column, unit and metadata key: `docs/formats.md` in the ringcap repository "
        "(`ringcap.io.tables`). Units: metres, radians, pixels, seconds; world frame metres with Z up; "
        "frames index the bout's synchronized timeline at the bout's `fps` (file metadata).",
        "",
        "## Bouts",
        "",
        "| bout | camset | sheet | status | reasons | frames | persons | tables (rows) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    summaries = {(b, c): s for b, c, s in parts}
    for entry in manifest.get("bouts", []):
        key = (entry["bout"], entry["camset"])
        summary = summaries.get(key, {"tables": {}, "persons": entry.get("persons") or 0})
        reasons = "; ".join(entry.get("reasons") or []).replace("|", "\\|")
        tables_cell = ", ".join(f"{k} ({n})" for k, n in summary["tables"].items()) or "-"
        lines.append(f"| {entry['bout']} | {entry['camset']} | {entry.get('sheet') or '-'} | {entry['status']} | "
                     f"{reasons or '-'} | {entry.get('frames') or 0} | {summary.get('persons') or 0} | "
                     f"{tables_cell} |")
    for bout, camset, summary in parts:  # partitions whose pair the manifest does not list (should not happen)
        if (bout, camset) not in status:
            tables_cell = ", ".join(f"{k} ({n})" for k, n in summary["tables"].items())
            lines.append(f"| {bout} | {camset} | - | unknown | - | {summary['frames']} | {summary['persons']} | "
                         f"{tables_cell} |")
    lines += [
        "",
        "## Licence",
        "",
        "Synthetic bouts (those with `gt_*` tables) are rendered by ringcap from its shipped body model, which is "
        "derived from CC0 1.0 MakeHuman / MPFB2 assets (via PyPI `anny`, whose code is Apache-2.0); the synthetic "
        "videos, ground truth and reconstructions are distributed under Apache-2.0 with ringcap. Bouts recorded "
        "from real video carry the licence of their source recordings.",
        "",
    ]
    return "\n".join(lines)
