"""The repository stands alone: what its code and docs refer to is in it, and what its code imports is declared.

A module that imports a package only some other dependency happens to pull in today (``vsdemo/app/load.py``
and websockets, msgspec, zstandard, which come with viser) breaks the day that dependency drops it; a
docstring that points at a file the repository does not hold sends a newcomer nowhere.
"""

from __future__ import annotations

import ast
import functools
import importlib.metadata
import re
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
#: modules whose distribution the metadata does not name: pin installs pinocchio under its cmeel prefix, and
#: the bench extra's packages are not installed by the test extra
KNOWN_PROVIDERS = {"pinocchio": {"pin"}, "machinevisiontoolbox": {"machinevision-toolbox-python"},
                   "spatialmath": {"spatialmath-python"}}
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
#: what the repository's files are: the code, the tests, the lessons, the README, CI
TEXT_FILES = sorted([*ROOT.glob("vsdemo/**/*.py"), *ROOT.glob("tests/**/*.py"), *ROOT.glob("lessons/*.toml"),
                     ROOT / "README.md", ROOT / "pyproject.toml", *ROOT.glob(".ci/*")])


def _requirement_name(requirement: str) -> str:
    """The distribution a requirement names, normalised: "dask[distributed]>=2024.1" -> "dask"."""
    return re.split(r"[\s\[<>=~!;]", requirement.strip(), maxsplit=1)[0].lower().replace("_", "-")


def _declared() -> dict[str, set[str]]:
    """Distribution name -> the groups that declare it ("" for the dependencies, else the extra's name)."""
    groups = {"": PYPROJECT["project"]["dependencies"], **PYPROJECT["project"]["optional-dependencies"]}
    declared: dict[str, set[str]] = {}
    for group, requirements in groups.items():
        for requirement in requirements:
            declared.setdefault(_requirement_name(requirement), set()).add(group)
    return declared


def _imported_top_level(path: Path) -> set[str]:
    """The top-level modules a file imports, at any depth of its code (a lazy import counts too)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


@functools.cache
def _providers() -> dict[str, set[str]]:
    """Top-level module -> the distributions that install it (installed ones, and KNOWN_PROVIDERS)."""
    found = {module: {d.lower().replace("_", "-") for d in distributions}
             for module, distributions in importlib.metadata.packages_distributions().items()}
    for module, distributions in KNOWN_PROVIDERS.items():
        found.setdefault(module, set()).update(distributions)
    return found


def _third_party(path: Path) -> set[str]:
    return {name for name in _imported_top_level(path)
            if name not in sys.stdlib_module_names and name not in {"vsdemo", "__future__"}}


@pytest.mark.parametrize("path", sorted(ROOT.glob("vsdemo/**/*.py")), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_every_package_the_code_imports_is_declared(path):
    """By the distribution that provides it (cv2 -> opencv-python-headless, pinocchio -> pin)."""
    declared = _declared()
    missing = []
    for module in sorted(_third_party(path)):
        distributions = _providers().get(module, set())
        if not distributions & set(declared):
            missing.append(f"{module} (from {', '.join(sorted(distributions)) or 'no installed distribution'})")
    assert not missing, f"{path.relative_to(ROOT)} imports undeclared packages: {missing}"


def test_the_test_tools_are_in_the_test_extra():
    """What the tests import beyond the package's own dependencies comes with `pip install -e ".[test]"`."""
    declared = _declared()
    usable = {name for name, groups in declared.items() if groups & {"", "test"}}
    missing = set()
    for path in ROOT.glob("tests/**/*.py"):
        for module in _third_party(path):
            distributions = _providers().get(module, set())
            if distributions and not distributions & usable:
                missing.add(f"{module} ({path.name})")
    assert not missing, sorted(missing)


def test_no_file_refers_to_a_file_the_repository_does_not_hold():
    """The design notes and the seed documents the project started from live outside the repository."""
    outside = re.compile(r"DESIGN\.md|\.\./shared|shared/seeds|VISER_NOTES|DEVELOPERS\.md")
    offenders = [f"{path.relative_to(ROOT)}:{n}" for path in TEXT_FILES if path != Path(__file__).resolve()
                 for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1)
                 if outside.search(line)]
    assert not offenders, offenders


def _quick_start() -> list[str]:
    """The command lines of the README's Quick start."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    block = text.split("## Quick start", 1)[1].split("```bash\n", 1)[1].split("```", 1)[0]
    return [line for line in block.splitlines() if line.strip()]


def test_ci_runs_the_readmes_test_line_as_written():
    serve, test = _quick_start()
    assert serve.endswith("vsdemo serve") and test.endswith("-m pytest")
    commands = [line for line in (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()
                if line.strip() and not line.lstrip().startswith("#")]
    assert commands[-1] == test


def test_the_quick_start_makes_an_environment_of_its_own():
    """No system packages: the lines must work on a machine that has none of the dependencies, and must
    not pick up other releases of them where a machine has some."""
    for line in _quick_start():
        assert line.startswith("python3 -m venv .venv && ") and "--system-site-packages" not in line
