"""The dataset-wide index: every bout x camera set present under ``results/``, whichever bout sheet produced it.

Rows come from the QA metrics on disk (``results/qa/*/*/metrics.json``), the dataset's partitions, the current
run's pairs and the previous index's entries (so a bout that failed in an earlier run with another sheet stays
listed); each row has a status:

- the QA verdict (``metrics.json`` ``"verdict": {"status": "ok" | "warn" | "fail", "reasons": [...]}``; a file
  without one is ``ok``), when the bout x camera set's QA exists and its dataset tables were written;
- ``failed`` when a job failed (its reason: the first error its jobs logged, as the logs say).

Written at the end of every run: ``results/dataset/index.html``, ``manifest.json`` and the card ``README.md``.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any, Iterable, Mapping

from ringcap.io.atomic import write_text
from ringcap.qa.pages import IndexRow, render_dataset_index

ERROR_LINE = re.compile(r" ERROR ringcap[\w.]*: (.*)$")
VERDICTS = ("ok", "warn", "fail")
FAILED = "failed"
NOT_RUN = "not run (an upstream job failed or was skipped)"
# Best first: a bout's hours count as usable by the best verdict among its camera sets.
STATUS_RANK = {"ok": 0, "warn": 1, "fail": 2, FAILED: 3}


# Rules in data-flow order (log directories): the first error upstream is the cause of what failed after it. The
# 2D checks come before association: a camera set whose 2D model sees no one fails association for that reason.
RULE_ORDER = ("synth", "ingest", "track", "pose2d", "import_keypoints", "keypoints_from_ground_truth", "checks_2d",
              "associate", "triangulate", "fit", "ground", "physics", "qa", "export", "dataset")


def _upstream_first(path: Path, logs_dir: Path) -> tuple[int, str]:
    rule = path.relative_to(logs_dir).parts[0]
    return (RULE_ORDER.index(rule) if rule in RULE_ORDER else len(RULE_ORDER), str(path))


def failure_reason(logs_dir: Path, bout: str, camset: str, other_camsets: Iterable[str] = ()) -> str | None:
    """The first error logged by a job of this bout, upstream first (:data:`RULE_ORDER`): per-bout logs
    ``logs/{rule}/{bout}.log`` and per-camera or per-camera-set logs ``logs/{rule}/{bout}/{name}.log``, except those
    of the other camera sets, then the dataset table jobs of this camera set
    (``logs/dataset/{bout}/{camset}/{table}.log``)."""
    skip = set(other_camsets) - {camset}
    candidates = sorted([*logs_dir.glob(f"*/{bout}.log"),
                         *(p for p in logs_dir.glob(f"*/{bout}/*.log") if p.stem not in skip),
                         *(logs_dir / "dataset" / bout / camset).glob("*.log")],
                        key=lambda p: _upstream_first(p, logs_dir))
    for path in candidates:
        error = _logged_error(path)
        if error:
            return f"{path.relative_to(logs_dir).parts[0]}: {error}"
    return None


def _logged_error(log: Path) -> str | None:
    """The first ringcap error line of one job log (None when the file is absent or clean)."""
    if not log.is_file():
        return None
    for line in log.read_text(encoding="utf-8", errors="replace").splitlines():
        match = ERROR_LINE.search(line)
        if match:
            return match.group(1)
    return None


def export_error(logs_dir: Path, bout: str, camset: str) -> str | None:
    """The first error of this bout x camera set's export or dataset table jobs, prefixed with the rule."""
    logs = [logs_dir / "export" / bout / f"{camset}.log", *sorted((logs_dir / "dataset" / bout / camset).glob("*.log"))]
    for log in logs:
        error = _logged_error(log)
        if error:
            return f"{log.relative_to(logs_dir).parts[0]}: {error}"
    return None


def verdict(metrics: Mapping[str, Any]) -> tuple[str, tuple[str, ...]]:
    """(status, reasons) of a QA ``metrics.json``: its ``verdict``, or ``ok`` without reasons when it has none."""
    found = metrics.get("verdict")
    if not isinstance(found, Mapping):
        return "ok", ()
    status = found.get("status", "ok")
    reasons = tuple(str(r) for r in found.get("reasons") or ())
    if status not in VERDICTS:
        return "warn", (f"unknown QA verdict {status!r}", *reasons)
    return status, reasons


def read_previous_manifest(results_dir: Path) -> dict[tuple[str, str], dict[str, Any]]:
    """The entries of the dataset manifest a previous run left, by (bout, camset); empty when none or unreadable."""
    path = results_dir / "dataset" / "manifest.json"
    try:
        entries = json.loads(path.read_text(encoding="utf-8")).get("bouts", [])
    except (OSError, ValueError, AttributeError):
        return {}
    return {(e["bout"], e["camset"]): e for e in entries if isinstance(e, dict) and "bout" in e and "camset" in e}


def discover_pairs(results_dir: Path, current: Iterable[tuple[str, str]] = (),
                   previous: Iterable[tuple[str, str]] = ()) -> list[tuple[str, str]]:
    """Every (bout, camset) present: with QA metrics, with dataset tables, in this run's sheet or in the previous
    index; sorted."""
    from ringcap.export.dataset import dataset_partitions

    pairs = {(p.parts[-3], p.parts[-2]) for p in (results_dir / "qa").glob("*/*/metrics.json")}
    pairs |= set(dataset_partitions(results_dir / "dataset"))
    return sorted(pairs | set(current) | set(previous))


def collect_index_rows(pairs: Iterable[tuple[str, str]], results_dir: Path, logs_dir: Path,
                       sheets: Mapping[tuple[str, str], str | None] | None = None,
                       previous: Mapping[tuple[str, str], Mapping[str, Any]] | None = None) -> list[IndexRow]:
    """One row per (bout, camset): the QA verdict with its metrics when its QA exists (``failed`` when its export
    or dataset tables failed), else ``failed`` with the reason its logs give (or the previous index's)."""
    pairs = list(pairs)
    sheets, previous = sheets or {}, previous or {}
    camsets = {c for _, c in pairs}
    rows = []
    for bout, camset in pairs:
        before = previous.get((bout, camset), {})
        sheet = sheets.get((bout, camset)) or before.get("sheet")
        metrics_path = results_dir / "qa" / bout / camset / "metrics.json"
        if metrics_path.is_file():
            metrics = json.loads(metrics_path.read_text(encoding="utf-8"))
            status, reasons = verdict(metrics)
            error = export_error(logs_dir, bout, camset)
            if error:  # QA ran but the bout's exports failed: the QA page stays linked, the row is not usable
                status, reasons = FAILED, (error, *reasons)
            rows.append(IndexRow(bout, camset, status, "; ".join(reasons), f"../qa/{bout}/{camset}/index.html",
                                 metrics.get("stages", {}), reasons=reasons, sheet=sheet))
        else:
            reason = (failure_reason(logs_dir, bout, camset, camsets) or before.get("reason") or NOT_RUN)
            rows.append(IndexRow(bout, camset, FAILED, reason, None, {}, reasons=(reason,), sheet=sheet))
    return rows


def dataset_manifest(rows: Iterable[IndexRow], summaries: Mapping[tuple[str, str], Mapping[str, Any]] | None = None,
                     fps_by_bout: dict[str, float] | None = None) -> dict:
    """The dataset manifest: per bout x camera set its sheet, status, reasons, frames, hours and tables, and the
    totals: frames and hours over bouts with output (each bout once: its camera sets share one timeline), usable
    hours by the best verdict among a bout's camera sets (``ok``, and ``ok`` or ``warn``), counts per status.

    A pair's frames are those its dataset tables hold (``summaries``: :func:`ringcap.export.partition_summary`), else
    the ingest's count (a bout whose 3D stages do not run); fps from the tables' metadata, else the ingest's.
    """
    summaries = summaries or {}
    entries = []
    per_bout: dict[str, tuple[int, float, str]] = {}  # bout -> (frames, seconds, best status)
    for r in rows:
        ingest = r.metrics.get("ingest", {})
        summary = summaries.get((r.bout, r.camset)) or {}
        frames = summary.get("frames") or ingest.get("n_frames") or 0
        fps = summary.get("fps") or ingest.get("fps") or (fps_by_bout or {}).get(r.bout)
        seconds = frames / fps if fps and frames else 0.0
        entries.append({"bout": r.bout, "camset": r.camset, "sheet": r.sheet, "status": r.status, "reason": r.reason,
                        "reasons": list(r.reasons), "frames": int(frames), "hours": round(seconds / 3600.0, 6),
                        "persons": summary.get("persons") or ingest.get("n_boxers"),
                        "tables": dict(summary.get("tables", {}))})
        if r.status == FAILED:
            continue
        old = per_bout.get(r.bout)
        best = r.status if old is None or STATUS_RANK[r.status] < STATUS_RANK[old[2]] else old[2]
        per_bout[r.bout] = (max(int(frames), old[0] if old else 0), max(seconds, old[1] if old else 0.0), best)
    hours = lambda statuses: round(sum(s for _, s, b in per_bout.values() if b in statuses) / 3600.0, 6)  # noqa: E731
    counts = {status: sum(e["status"] == status for e in entries) for status in (*VERDICTS, FAILED)}
    return {"bouts": entries, "frames": sum(f for f, _, _ in per_bout.values()), "hours": hours(set(VERDICTS)),
            "usable_hours": {"ok": hours({"ok"}), "ok_warn": hours({"ok", "warn"})}, **counts,
            "sheets": sorted({e["sheet"] for e in entries if e["sheet"]})}


def write_dataset_index(pairs: Iterable[tuple[str, str]], results_dir: Path, logs_dir: Path,
                        sheet: str | None = None) -> dict:
    """Write ``results/dataset/index.html``, ``manifest.json`` and ``README.md`` over every bout x camera set
    present (:func:`discover_pairs`); ``pairs`` are this run's, ``sheet`` the bout sheet that listed them."""
    from ringcap.export import dataset_card_markdown, partition_summary

    current = list(pairs)
    previous = read_previous_manifest(results_dir)
    every = discover_pairs(results_dir, current, previous)
    rows = collect_index_rows(every, results_dir, logs_dir, {p: sheet for p in current}, previous)
    out = results_dir / "dataset"
    summaries = {(r.bout, r.camset): partition_summary(out, r.bout, r.camset) for r in rows}
    summaries = {k: s for k, s in summaries.items() if s["tables"]}
    manifest = dataset_manifest(rows, summaries)
    tiles = {"frames": manifest["frames"], "hours": manifest["hours"],
             "usable hours (ok)": manifest["usable_hours"]["ok"],
             "usable hours (ok+warn)": manifest["usable_hours"]["ok_warn"],
             **{status: manifest[status] for status in (*VERDICTS, FAILED)}}
    write_text(out / "manifest.json", json.dumps(manifest, indent=1))
    write_text(out / "index.html", render_dataset_index(rows, tiles))
    write_text(out / "README.md", dataset_card_markdown(manifest, [(b, c, s) for (b, c), s in summaries.items()]))
    return manifest
