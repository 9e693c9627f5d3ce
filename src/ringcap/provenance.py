"""Code versions of the library's stages, so that Snakemake re-runs a stage when its library code changes.

Snakemake already re-runs a job when its rule, script or params change; the library under ``src/ringcap`` is not
among those. Each rule passes ``code_hash(...)`` of the packages it runs as a param, so an edit there re-runs that
stage (and, through its outputs, what depends on it) and nothing else.
"""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path

from ringcap.errors import ConfigError
from ringcap.models import resolve_model_path

PACKAGE_ROOT = Path(__file__).resolve().parent
SOURCE_SUFFIXES = (".py", ".js")  # code; model files are data: :func:`model_hash` versions them by content


def code_hash(*modules: str) -> str:
    """Hash of the sources (Python, and JavaScript the QA pages inline) of the named ringcap modules or packages
    (``"triangulate"``, ``"cameras"``)."""
    digest = hashlib.sha256()
    for name in sorted(modules):
        path = PACKAGE_ROOT / name.replace(".", "/")
        files = sorted(f for f in path.rglob("*") if f.is_file() and f.suffix in SOURCE_SUFFIXES
                       and "__pycache__" not in f.parts) if path.is_dir() else [path.with_suffix(".py")]
        if not files or not all(f.is_file() for f in files):
            raise FileNotFoundError(f"no ringcap module or package named {name!r} under {PACKAGE_ROOT}")
        for f in files:
            digest.update(f.relative_to(PACKAGE_ROOT).as_posix().encode())
            digest.update(f.read_bytes())
    return digest.hexdigest()[:16]


def model_hash(path_or_name: str) -> str:
    """Content hash of a model file named in the settings (a path, or the name of a shipped asset:
    :func:`ringcap.models.resolve_model_path`), so that replacing the file re-runs what used it;
    ``"missing:<name>"`` when there is no such file (the job that opens it reports that)."""
    try:
        path = resolve_model_path(path_or_name)
    except ConfigError:
        return f"missing:{path_or_name}"
    stat = path.stat()
    return _file_hash(str(path.resolve()), stat.st_size, stat.st_mtime_ns)


@functools.lru_cache(maxsize=32)
def _file_hash(path: str, size: int, mtime_ns: int) -> str:
    """sha256 of a file's bytes (first 16 hex digits), read once per (path, size, mtime) per process."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()[:16]
