"""The product apart from its harness: what the wheel holds, and what the extras install.

The wheel is built from this checkout (pip wheel, no build isolation: hatchling comes
with the `test` extra) and must hold the fsgl package with its GLSL and assets, and
nothing of the test harness. The `test` extra alone must install every third-party
module the tests import.
"""

from __future__ import annotations

import ast
import subprocess
import sys
import zipfile
from email.parser import HeaderParser
from importlib.metadata import packages_distributions
from pathlib import Path, PurePosixPath

import pytest

import fsgl

# Under pytest-xdist (the README's test command) one worker runs this whole module:
# its tests share one wheel build.
pytestmark = pytest.mark.xdist_group("test_packaging")

pytest.importorskip("hatchling", reason="hatchling builds the wheel: pip install -e '.[test]'")
from packaging.requirements import Requirement  # noqa: E402  (hatchling's dependency)
from packaging.utils import canonicalize_name  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
TESTS = ROOT / "tests"
DATA = "fsgl/_data"  # pyproject.toml force-includes glsl/ and assets/ here


def _files(folder: Path) -> set[str]:
    """The files under ``folder``, relative to it, without Python caches."""
    return {p.relative_to(folder).as_posix() for p in folder.rglob("*")
            if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc"}


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> zipfile.ZipFile:
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "--no-build-isolation",
                    "--wheel-dir", str(out), str(ROOT)], check=True, timeout=120)
    (path,) = out.glob("fsgl-*.whl")
    with zipfile.ZipFile(path) as archive:
        yield archive


@pytest.fixture(scope="module")
def names(wheel) -> set[str]:
    return set(wheel.namelist())


def _metadata(wheel: zipfile.ZipFile):
    (name,) = [n for n in wheel.namelist() if n.endswith(".dist-info/METADATA")]
    return HeaderParser().parsestr(wheel.read(name).decode("utf-8"))


def test_the_wheel_holds_the_package_glsl_and_assets(names):
    modules = {f"fsgl/{name}" for name in _files(ROOT / "fsgl")}
    assert {n for n in names if n.startswith("fsgl/") and not n.startswith(DATA + "/")} == modules
    assert {n for n in names if n.startswith(f"{DATA}/glsl/")} == {f"{DATA}/glsl/{n}" for n in _files(ROOT / "glsl")}
    assert {n for n in names if n.startswith(f"{DATA}/assets/")} == {f"{DATA}/assets/{n}"
                                                                     for n in _files(ROOT / "assets")}
    assert f"{DATA}/assets/scenes/default.toml" in names and "fsgl/cli.py" in names
    # Nothing but the package and its metadata.
    assert {PurePosixPath(n).parts[0] for n in names} == {"fsgl", f"fsgl-{fsgl.__version__}.dist-info"}


def test_the_wheel_leaves_the_harness_out(names):
    kernels = {p.name for p in (TESTS / "glsl").glob("*")}
    assert kernels, "tests/glsl has no kernels to look for"
    for name in names:
        parts = PurePosixPath(name).parts
        assert not {"tests", "tools", "golden", "__pycache__"} & set(parts), name
        assert parts[-1] not in kernels | {"regression.py", "conftest.py", "manifest.json"}, name
        assert not parts[-1].startswith("test_") and not name.endswith(".pyc"), name


def test_the_wheel_has_the_command_and_the_extras(wheel):
    (entry_points,) = [n for n in wheel.namelist() if n.endswith(".dist-info/entry_points.txt")]
    assert "fsgl = fsgl.cli:main" in wheel.read(entry_points).decode("utf-8")
    assert set(_metadata(wheel).get_all("Provides-Extra")) == {"compare", "docs", "ray", "test"}


def _required(requirements: list[Requirement], extras: set[str]) -> set[str]:
    """The distributions fsgl needs with ``extras`` ("" for none), self-references expanded."""
    found: set[str] = set()
    for extra in sorted(extras):
        for req in requirements:
            if req.marker is not None and not req.marker.evaluate({"extra": extra}):
                continue
            if canonicalize_name(req.name) == "fsgl":
                found |= _required(requirements, set(req.extras) - extras)
            else:
                found.add(canonicalize_name(req.name))
    return found


def _imported_by_tests() -> set[str]:
    """Top-level third-party modules that the tests import or importorskip."""
    modules: set[str] = set()
    for path in TESTS.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                modules |= {alias.name.partition(".")[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                modules.add(node.module.partition(".")[0])
            elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                  and node.func.attr == "importorskip" and node.args and isinstance(node.args[0], ast.Constant)):
                modules.add(str(node.args[0].value).partition(".")[0])
    # The checkout's own modules: the tests' helpers and tools/ (benchmarks the tests run).
    local = {p.stem for p in TESTS.glob("*.py")} | {p.stem for p in (ROOT / "tools").glob("*.py")}
    local |= {"fsgl", "__future__"}
    return modules - local - set(sys.stdlib_module_names)


def test_the_test_extra_alone_installs_what_every_test_imports(wheel):
    requirements = [Requirement(text) for text in _metadata(wheel).get_all("Requires-Dist")]
    with_test = _required(requirements, {"", "test"})
    assert {"flip-evaluator", "matplotlib", "hatchling", "ray"} <= with_test
    providers = packages_distributions()
    missing = {}
    for module in sorted(_imported_by_tests()):
        distributions = {canonicalize_name(d) for d in providers.get(module, [])}
        if not distributions & with_test:
            missing[module] = sorted(distributions) or "not installed"
    assert not missing, f"imported by tests but not installed by fsgl[test]: {missing}"
