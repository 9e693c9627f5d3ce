"""The code version of a workflow script: the script and the import closure of its entry point in the package."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import ringcap.provenance as provenance
from ringcap.provenance import PACKAGE_ROOT, code_hash_of_script, import_closure

REPO = Path(__file__).resolve().parents[1]
SCRIPTS = REPO / "workflow" / "scripts"

FAKE_PACKAGE = {
    "__init__.py": "",
    "a.py": "from pkg import b  # b is a submodule\nfrom pkg.c import THING  # THING is a name in pkg.c\n",
    "b.py": "from . import d\n",
    "c.py": "from .sub.e import helper\nTHING = 1\n",
    "d.py": "import json\n\ndef page():\n    return open('app.js').read()\n",
    "sub/__init__.py": "",
    "sub/e.py": "def helper():\n    from ..f import VALUE  # deferred: still a dependency\n    return VALUE\n",
    "f.py": "VALUE = 2\n",
    "unused.py": "import pkg.a\n",  # imports the closure, is not in it
    "static/app.js": "console.log(1);\n",
    "static/other.js": "console.log(2);\n",
}


def write_fake_package(root: Path) -> Path:
    for name, text in FAKE_PACKAGE.items():
        (root / "pkg" / name).parent.mkdir(parents=True, exist_ok=True)
        (root / "pkg" / name).write_text(text)
    (root / "entry.py").write_text("import os\nimport pkg.a\nfrom pkg import sub\n")
    return root / "pkg"


def test_the_closure_follows_absolute_relative_and_submodule_imports_and_named_assets(tmp_path):
    package = write_fake_package(tmp_path)
    closure = [p.relative_to(package).as_posix() for p in import_closure(tmp_path / "entry.py", package)]
    assert closure == ["__init__.py", "a.py", "b.py", "c.py", "d.py", "f.py", "static/app.js", "sub/__init__.py",
                       "sub/e.py"]


@pytest.mark.parametrize("edited, changes", [
    ("d.py", True),  # imported through b (relative import), imported by a (from pkg import b)
    ("f.py", True),  # a relative import two levels up, inside a function
    ("sub/__init__.py", True),  # a package on the way runs
    ("static/app.js", True),  # named by d.py
    ("unused.py", False),
    ("static/other.js", False),
])
def test_editing_an_imported_module_changes_the_hash_and_editing_another_does_not(tmp_path, monkeypatch, edited,
                                                                                  changes):
    package = write_fake_package(tmp_path)
    monkeypatch.setattr(provenance, "PACKAGE_ROOT", package)
    before = code_hash_of_script(tmp_path / "entry.py")
    with open(package / edited, "a") as fh:
        fh.write("\n// edit\n" if edited.endswith(".js") else "\n# edit\n")
    assert (code_hash_of_script(tmp_path / "entry.py") != before) == changes


def test_the_hash_is_the_same_in_another_process_and_another_checkout(tmp_path, monkeypatch):
    package = write_fake_package(tmp_path / "one")
    monkeypatch.setattr(provenance, "PACKAGE_ROOT", package)
    here = code_hash_of_script(tmp_path / "one" / "entry.py")
    shutil.copytree(tmp_path / "one", tmp_path / "two")
    monkeypatch.setattr(provenance, "PACKAGE_ROOT", tmp_path / "two" / "pkg")
    assert code_hash_of_script(tmp_path / "two" / "entry.py") == here
    code = ("import pathlib, ringcap.provenance as p; p.PACKAGE_ROOT = pathlib.Path(r'{}');"
            "print(p.code_hash_of_script(r'{}'))").format(package, tmp_path / "one" / "entry.py")
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True).stdout.strip() == here


def test_editing_the_script_itself_changes_its_hash(tmp_path, monkeypatch):
    package = write_fake_package(tmp_path)
    monkeypatch.setattr(provenance, "PACKAGE_ROOT", package)
    before = code_hash_of_script(tmp_path / "entry.py")
    (tmp_path / "entry.py").write_text((tmp_path / "entry.py").read_text() + "print(1)\n")
    assert code_hash_of_script(tmp_path / "entry.py") != before


def test_the_fit_script_s_closure_holds_what_it_runs_and_not_the_training_tools():
    closure = {p.relative_to(PACKAGE_ROOT).as_posix() for p in import_closure(SCRIPTS / "fit.py", PACKAGE_ROOT)}
    # What the fit imports beyond its own package (listed by hand before, and missed).
    assert {"fit/stage.py", "io/keypoints2d.py", "triangulate/stage.py", "associate/result.py", "settings.py",
            "body/lbs.py", "__init__.py"} <= closure
    assert not {"fit/train_priors.py", "body/build_from_anny.py", "qa/report.py", "physics/stage.py"} & closure
    assert not any(p.startswith("models/train_") for p in closure)


def test_the_qa_script_s_closure_holds_the_javascript_its_pages_inline():
    closure = {p.relative_to(PACKAGE_ROOT).as_posix() for p in import_closure(SCRIPTS / "qa.py", PACKAGE_ROOT)}
    assert {"qa/viewer.py", "qa/static/viewer.js"} <= closure


def test_every_workflow_script_has_a_code_version():
    hashes = {s.name: code_hash_of_script(s) for s in SCRIPTS.glob("*.py")}
    assert len(hashes) >= 10 and all(len(h) == 16 for h in hashes.values())
    assert len(set(hashes.values())) == len(hashes)  # each script is in its own hash
    with pytest.raises(FileNotFoundError, match="no workflow script"):
        code_hash_of_script(SCRIPTS / "no_such_script.py")
