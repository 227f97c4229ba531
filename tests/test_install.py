"""vsdemo as a user installs it: a wheel built from this checkout, installed into a fresh virtual
environment, run from a folder outside the checkout.

The lessons (``lessons/``) and the robot descriptions (``assets/``) must ship inside the wheel
(``pyproject.toml`` maps them to ``vsdemo/_lessons`` and ``vsdemo/_assets``) and be found there.
The dependencies are not downloaded: the new environment sees the packages of the one the tests run
in (``_share_packages``: the same folders in the same order, and their ``.pth`` hooks, through which
some packages become importable at all: pinocchio, pip's ``pin``, only through ``cmeel.pth``), and the
wheel is installed with ``--no-deps``. Nothing may import the checkout: no PYTHONPATH, a working
directory in the test's temporary folder, and the imported vsdemo is checked to be the installed one.

The whole module takes about 15-20 s (the wheel's build fetches setuptools into pip's isolated
build environment, as ``pip install .`` does).
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import site
import socket
import subprocess
import sys
import time
import tomllib
import urllib.request
import zipfile
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
LESSONS = sorted(p.stem for p in (ROOT / "lessons").glob("*.toml"))
ASSETS = sorted(p.relative_to(ROOT / "assets").as_posix() for p in (ROOT / "assets").rglob("*") if p.is_file())
#: what the build reads: the top level that an sdist would hold
SOURCES = ("pyproject.toml", "README.md", "vsdemo", "lessons", "assets")
DATA_PACKAGES = {"vsdemo._lessons", "vsdemo._assets", "vsdemo._assets.robots"}


def _code_packages() -> set[str]:
    """Every folder of vsdemo/ that holds Python code, as a package name."""
    folders = {p.parent for p in (ROOT / "vsdemo").rglob("*.py") if "__pycache__" not in p.parts}
    return {".".join(("vsdemo", *f.relative_to(ROOT / "vsdemo").parts)) for f in folders}


def test_pyproject_lists_every_package():
    """A mapped package-dir needs the packages listed by name: a new subpackage must be added there."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["setuptools"]
    assert set(config["packages"]) == _code_packages() | DATA_PACKAGES
    assert config["package-dir"] == {"vsdemo._lessons": "lessons", "vsdemo._assets": "assets"}


@dataclass(frozen=True)
class Installed:
    wheel: Path
    venv: Path
    cwd: Path  # outside the checkout
    env: dict[str, str]

    @property
    def python(self) -> Path:
        return self.venv / "bin" / "python"

    def vsdemo(self, *args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
        return subprocess.run([str(self.venv / "bin" / "vsdemo"), *args], cwd=self.cwd, env=env or self.env,
                              capture_output=True, text=True, timeout=120)

    def lesson_file(self, name: str) -> str:
        """The installed package's file of a lesson, found by name (``vsdemo.lessons.find_lesson``)."""
        p = subprocess.run([str(self.python), "-c", f"from vsdemo.lessons import find_lesson; print(find_lesson({name!r}))"],
                           cwd=self.cwd, env=self.env, capture_output=True, text=True, timeout=60)
        assert p.returncode == 0, p.stderr
        path = Path(p.stdout.strip())
        assert path.is_file() and path.is_relative_to(self.venv), path
        return str(path)


def _clean_env() -> dict[str, str]:
    """The environment without anything that would point Python or vsdemo at the checkout."""
    env = {k: v for k, v in os.environ.items()
           if k not in {"PYTHONPATH", "PYTHONHOME", "PYTHONSTARTUP", "VSDEMO_LESSONS", "VIRTUAL_ENV"}}
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    return env


def _run(*args: str | Path, cwd: Path, env: dict[str, str], timeout: float = 300) -> None:
    p = subprocess.run([str(a) for a in args], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert p.returncode == 0, f"{' '.join(map(str, args))}\n{p.stdout[-3000:]}\n{p.stderr[-3000:]}"


#: run at the start-up of the new environment (from a .pth file): the folders of the tests' environment
#: after its own, each with its .pth hooks run as the site module runs them, except vsdemo's own (an
#: editable install of the checkout would then be importable)
_SHARE = """\
import os, site, sys
for folder in {folders!r}:
    if folder in sys.path or not os.path.isdir(folder):
        continue
    sys.path.append(folder)
    for name in sorted(os.listdir(folder)):
        if name.endswith(".pth") and "vsdemo" not in name:
            site.addpackage(folder, name, set(sys.path))
"""


def _share_packages(venv: Path) -> None:
    """Let the environment ``venv`` import what the tests' environment imports, vsdemo aside.

    A plain folder in a .pth file is not enough: a folder added that way does not have its own .pth
    files run, and pinocchio (pip's ``pin``) is importable only through its ``cmeel.pth``. Nor is
    ``--system-site-packages``: the tests run in the README's virtual environment, whose packages are
    not the system's, and the system's may be other releases of the same packages.
    """
    folders = [*site.getsitepackages(), *([site.getusersitepackages()] if site.ENABLE_USER_SITE else [])]
    (purelib,) = venv.glob("lib/python*/site-packages")
    (purelib / "_tests_environment.py").write_text(_SHARE.format(folders=folders), encoding="utf-8")
    (purelib / "_tests_environment.pth").write_text("import _tests_environment\n", encoding="utf-8")


def test_the_new_environment_imports_what_the_tests_import(installed):
    """pinocchio included: the robots need it, and it is importable only through a .pth hook."""
    code = "import numpy, scipy, cv2, viser, pinocchio, yourdfpy; print(numpy.__file__)"
    p = subprocess.run([str(installed.python), "-c", code], cwd=installed.cwd, env=installed.env,
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    import numpy
    assert Path(p.stdout.strip()) == Path(numpy.__file__), "the same numpy as the tests' environment"


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> Installed:
    tmp = tmp_path_factory.mktemp("install")
    env = _clean_env()
    # Build from a copy: an in-tree build would write build/ and *.egg-info into the checkout, and
    # setuptools copies a stale build/lib into the wheel (a module deleted since would still ship).
    src = tmp / "src"
    src.mkdir()
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info")
    for name in SOURCES:
        origin = ROOT / name
        if origin.is_dir():
            shutil.copytree(origin, src / name, ignore=ignore)
        else:
            shutil.copy2(origin, src / name)
    dist = tmp / "dist"
    _run(sys.executable, "-m", "pip", "wheel", src, "--no-deps", "-w", dist, cwd=tmp, env=env)
    (wheel,) = dist.glob("vsdemo-*.whl")

    venv = tmp / "venv"
    _run(sys.executable, "-m", "venv", "--without-pip", venv, cwd=tmp, env=env)
    _share_packages(venv)
    # this pip installs into the new environment (pip >= 22.3): no pip needed inside it
    _run(sys.executable, "-m", "pip", "--python", venv / "bin" / "python", "install", "--no-deps",
         wheel, cwd=tmp, env=env)

    cwd = tmp / "elsewhere"
    cwd.mkdir()
    return Installed(wheel=wheel, venv=venv.resolve(), cwd=cwd, env=env)


def test_the_wheel_holds_the_code_the_lessons_and_the_assets(installed):
    names = set(zipfile.ZipFile(installed.wheel).namelist())
    code = {p.relative_to(ROOT).as_posix() for p in (ROOT / "vsdemo").rglob("*.py") if "__pycache__" not in p.parts}
    assert code <= names, sorted(code - names)
    assert {f"vsdemo/_lessons/{n}.toml" for n in LESSONS} <= names
    assert {f"vsdemo/_assets/{a}" for a in ASSETS} <= names
    assert "vsdemo/_assets/robots/pan_tilt.urdf" in names
    assert not [n for n in names if n.split("/")[0] in {"lessons", "assets", "tests"}], "top-level folders in site-packages"


def test_the_venv_imports_the_installed_package_and_its_data(installed):
    code = ("import json, vsdemo, vsdemo.lessons as lessons, vsdemo.robots.model as model; "
            "print(json.dumps([vsdemo.__file__, str(lessons.lessons_dir()), str(model._robots_folder())]))")
    p = subprocess.run([str(installed.python), "-c", code], cwd=installed.cwd, env=installed.env,
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    for path in map(Path, json.loads(p.stdout)):
        assert path.resolve().is_relative_to(installed.venv), f"{path} is not in {installed.venv}"
        assert not path.resolve().is_relative_to(ROOT)
        assert path.exists()


def test_list_names_every_lesson_the_default_first(installed):
    p = installed.vsdemo("list")
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    names = [line.split()[0] for line in lines]
    assert sorted(names) == LESSONS
    assert names[0] == "ibvs-four-points" and lines[0].endswith("(default)")
    assert {"pan-tilt", "scara-four-schemes"} <= set(names)


def test_vsdemo_lessons_still_points_elsewhere(installed, tmp_path):
    shutil.copy(ROOT / "lessons" / "ibvs-four-points.toml", tmp_path / "mine.toml")
    p = installed.vsdemo("list", env={**installed.env, "VSDEMO_LESSONS": str(tmp_path)})
    assert p.returncode == 0, p.stderr
    assert [line.split()[0] for line in p.stdout.splitlines()] == ["mine"]


@pytest.mark.parametrize("name, expected", [
    ("ibvs-four-points", "converged after 419 iterations"),
    ("pan-tilt", "converged after"),  # a robot lesson: needs assets/robots/pan_tilt.urdf
])
def test_run_a_lesson_of_the_installed_package(installed, name, expected):
    p = installed.vsdemo("run", installed.lesson_file(name))
    assert p.returncode == 0, p.stderr
    assert expected in p.stdout


def test_check_a_lesson_of_the_installed_package(installed):
    files = [installed.lesson_file(n) for n in ("pan-tilt", "scara-four-schemes")]
    p = installed.vsdemo("check", *files)
    assert p.returncode == 0, p.stderr
    assert [line.split(": ok (")[0] for line in p.stdout.splitlines()] == files


def test_run_a_lesson_by_name(installed):
    p = installed.vsdemo("run", "pan-tilt")
    assert p.returncode == 0, p.stderr
    assert "converged after" in p.stdout


def test_check_a_lesson_by_name(installed):
    p = installed.vsdemo("check", "pan-tilt")
    assert p.returncode == 0, p.stderr
    assert ": ok (" in p.stdout


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_serve_opens_a_robot_lesson(installed):
    port = _free_port()
    server = subprocess.Popen([str(installed.venv / "bin" / "vsdemo"), "serve", "pan-tilt", "--port", str(port)],
                              cwd=installed.cwd, env=installed.env, stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True)
    try:
        status, deadline = None, time.monotonic() + 60
        while status is None and server.poll() is None and time.monotonic() < deadline:
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=2) as response:
                    status = response.status
            except OSError:
                time.sleep(0.2)
    finally:
        if server.poll() is None:
            server.send_signal(signal.SIGINT)  # the server stops cleanly on Ctrl-C
            try:
                server.wait(timeout=20)
            except subprocess.TimeoutExpired:
                server.kill()
        output = server.communicate(timeout=20)[0]
    assert status == 200, output
    assert f"serving pan-tilt at http://127.0.0.1:{port}" in output


def test_a_sweep_and_the_python_api_take_a_lesson_name_outside_the_checkout(installed):
    p = installed.vsdemo("sweep", "ibvs-four-points", "--vary", "start.cMo[5]=-180:180:37", "--out", "-")
    assert p.returncode == 0, p.stderr
    rows = p.stdout.strip().splitlines()
    assert rows[0].split(",")[0] == "start.cMo[5]" and len(rows) == 1 + 37
    code = ("import vsdemo; r = vsdemo.simulate(vsdemo.load_scenario('ibvs-four-points', "
            "overrides={'control.gain': 1.0})); print(r.stop_reason, r.iterations)")
    p = subprocess.run([str(installed.python), "-c", code], cwd=installed.cwd, env=installed.env,
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert p.stdout.split() == ["converged", "207"]  # the README's example
