"""The training and build tools live in ringcap.training, outside the runtime stages, and packages import no cycle."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "ringcap"
TOOLS = ("train_detector", "train_pose", "train_priors", "build_from_anny")


def ringcap_imports(path: Path) -> set[str]:
    """Every ``ringcap.*`` module a file imports, at any depth of its code (lazy imports included)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("ringcap")}
        elif isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("ringcap"):
            found.add(node.module)
    return found


def package_of(path: Path) -> str:
    return path.relative_to(SRC).with_suffix("").parts[0]  # "cameras" for cameras.py, "fit" for fit/stage.py


def test_no_runtime_module_imports_the_training_tools() -> None:
    offenders = {str(p.relative_to(SRC)): sorted(m for m in ringcap_imports(p) if m.startswith("ringcap.training"))
                 for p in SRC.rglob("*.py") if package_of(p) != "training"}
    assert {k: v for k, v in offenders.items() if v} == {}
    for tool in TOOLS:
        assert [p.parent.name for p in SRC.rglob(f"{tool}.py")] == ["training"]


def test_detect_and_models_do_not_import_each_other_in_a_cycle() -> None:
    graph: dict[str, set[str]] = {}
    for path in SRC.rglob("*.py"):
        deps = {m.split(".")[1] for m in ringcap_imports(path) if m.count(".") >= 1}
        graph.setdefault(package_of(path), set()).update(deps - {package_of(path)})
    assert "detect" not in graph["models"] and "pose2d" not in graph["models"]
    assert graph["models"] <= {"errors"}  # the shipped-model resolver needs nothing but the error type


def test_a_tool_runs_as_a_module() -> None:
    done = subprocess.run([sys.executable, "-m", "ringcap.training.train_detector", "--help"], capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "--out" in done.stdout
