"""Code versions of the library's stages, so that Snakemake re-runs a stage when the code it runs changes.

Snakemake already re-runs a job when its rule, script or params change; the library under ``src/ringcap`` is not
among those. Each rule passes ``code_hash_of_script(<its script>)`` as a param: a hash of the script and of every
ringcap module it imports, directly or through other ringcap modules (found by parsing, not by importing), plus the
assets those modules name (the JavaScript the QA pages inline). An edit to a module a stage runs re-runs that stage
(and, through its outputs, what depends on it); an edit to a module it does not import (a training tool, another
stage) does not.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import re
from pathlib import Path

from ringcap.errors import ConfigError
from ringcap.models import resolve_model_path

PACKAGE_ROOT = Path(__file__).resolve().parent
PACKAGE = PACKAGE_ROOT.name
# Non-Python files that are code: a module naming one in a string literal (``"viewer.js"``) depends on it.
ASSET_SUFFIXES = (".js",)


def code_hash_of_script(script: str | Path) -> str:
    """Hash (16 hex digits) of a workflow script and of its import closure in the ringcap package
    (:func:`import_closure`, under :data:`PACKAGE_ROOT`). Stable across processes and checkouts: files in sorted
    order, named by their path relative to the package (the script by its file name)."""
    script = Path(script)
    if not script.is_file():
        raise FileNotFoundError(f"no workflow script {script}")
    digest = hashlib.sha256()
    digest.update(f"script:{script.name}\0".encode())
    digest.update(script.read_bytes())
    for path in import_closure(script, PACKAGE_ROOT):
        digest.update(f"\0{path.relative_to(PACKAGE_ROOT).as_posix()}\0".encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def import_closure(entry: Path, root: Path, package: str | None = None) -> list[Path]:
    """The files of package ``package`` (directory ``root``; default: its name) that running ``entry`` imports,
    sorted: every module an ``import`` statement anywhere in ``entry`` names, transitively (absolute and relative
    imports, ``from pkg import submodule``), the ``__init__.py`` of each package on the way (Python runs them), and
    the asset files (:data:`ASSET_SUFFIXES`) a module of the closure names in a string literal, found under that
    module's package directory. Modules outside the package are not followed."""
    root = Path(root)
    package = package or root.name
    seen: set[Path] = set()
    assets: set[Path] = set()
    files: dict[str, Path | None] = {}  # module name -> its file, looked up once per closure
    todo: list[tuple[Path, str | None]] = [(Path(entry), None)]  # (file, its module name; None: the script)
    while todo:
        path, module = todo.pop()
        imports, literals = _parse(str(path), *_stamp(path))
        current_package = None
        if module is not None:
            current_package = module if path.name == "__init__.py" else module.rpartition(".")[0]
            assets.update(_named_assets(path.parent, literals))
        for name in _imported_modules(imports, current_package, package):
            if name not in files:
                files[name] = _module_file(root, package, name)
            found = files[name]
            if found is not None and found not in seen:
                seen.add(found)
                todo.append((found, name))
    return sorted(seen | assets)


def _stamp(path: Path) -> tuple[int, int]:
    stat = path.stat()
    return stat.st_size, stat.st_mtime_ns


@functools.lru_cache(maxsize=1024)
def _parse(path: str, size: int, mtime_ns: int) -> tuple[tuple[tuple[int, str, tuple[str, ...]], ...], frozenset[str]]:
    """The import statements of a Python file, as (level, module, names) (``import a.b``: (0, "a.b", ())), wherever
    they stand (in functions, ``if``/``try`` blocks), and the asset names among its string literals; parsed once per
    (path, size, mtime) per process."""
    source = Path(path).read_bytes()
    imports: list[tuple[int, str, tuple[str, ...]]] = []
    for node in _statements(ast.parse(source, filename=path).body):
        if isinstance(node, ast.Import):
            imports.extend((0, alias.name, ()) for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            imports.append((node.level, node.module or "", tuple(alias.name for alias in node.names)))
    literals = frozenset(m.decode() for m in _ASSET_LITERAL.findall(source))
    return tuple(imports), literals


# A quoted file name ending in an asset suffix (string literals, read from the source: cheaper than walking every
# expression node, and a name in a comment only costs a spurious dependency).
_ASSET_LITERAL = re.compile(rb"""["']([^"'\s]+(?:%s))["']""" % b"|".join(re.escape(s.encode()) for s in ASSET_SUFFIXES))


def _statements(nodes):
    """Every statement in ``nodes`` and in the blocks nested in them (functions, classes, if/for/while/with/try/match
    bodies); import statements are statements, so expressions need not be visited."""
    for node in nodes:
        yield node
        for field in ("body", "orelse", "finalbody", "handlers", "cases"):
            children = getattr(node, field, None)
            if isinstance(children, list):
                yield from _statements(children)


def _imported_modules(imports, current_package: str | None, package: str) -> list[str]:
    """Dotted names of the package's modules the import statements may load: each module named, its parent
    packages, and for ``from m import n`` also ``m.n`` (a submodule when such a file exists)."""
    names: list[str] = []
    for level, module, members in imports:
        if level:
            if current_package is None:  # a relative import outside the package (a script): nothing to follow
                continue
            base = current_package.split(".")
            base = base[:len(base) - (level - 1)] if level > 1 else base
            module = ".".join([*base, module] if module else base)
        if module != package and not module.startswith(package + "."):
            continue
        parts = module.split(".")
        names.extend(".".join(parts[:i]) for i in range(1, len(parts) + 1))
        names.extend(f"{module}.{member}" for member in members if member != "*")
    return names


def _module_file(root: Path, package: str, name: str) -> Path | None:
    """The file of module ``name`` of the package under ``root`` (a package's ``__init__.py``), None when there is
    none (``from m import name`` of a function, a class or a constant)."""
    base = root.joinpath(*name.split(".")[1:]) if name != package else root
    for candidate in (base / "__init__.py", base.with_suffix(".py")):
        if candidate.is_file():
            return candidate
    return None


def _named_assets(directory: Path, literals: frozenset[str]) -> set[Path]:
    """Files under ``directory`` whose name ends a string literal of its module (``"viewer.js"``, ``"static/a.js"``)."""
    found: set[Path] = set()
    for literal in literals:
        name = Path(literal).name
        found.update(p for p in directory.rglob(name) if p.is_file() and "__pycache__" not in p.parts
                     and p.as_posix().endswith(literal))
    return found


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
