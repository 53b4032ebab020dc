"""Each command imports only what it uses: run-scenario (with build-fmu, which it calls when the FMU
is missing, and the process that compiles its loop on a first run) import exactly the core
dependencies of pyproject.toml and nothing of an extra, so that the core can neither grow nor
shrink unnoticed; every command's --help imports nothing beyond the core. Each case runs the command's console entry in a fresh interpreter and reads
``sys.modules`` at its exit, with who imported each package first."""

from __future__ import annotations

import ast
import importlib.metadata
import json
import re
import sys
import tomllib
from pathlib import Path

import pytest
from console_run import REPO, run_console

OURS = ("controller", "fmu_src")
# The extras' modules (and the heavy ones nothing of run-scenario needs).
FORBIDDEN = {"dask", "distributed", "cma", "matplotlib", "jupyter", "jupyter_core", "jupyter_client", "nbclient",
             "nbconvert", "nbformat", "IPython", "ipykernel", "skfuzzy", "networkx", "pandas", "scipy", "foxglove",
             "websockets"}
COMMANDS = ("build-fmu", "run-scenario", "export-ssp", "run-sweep", "tune-fuzzy", "search-worst-case", "run-notebooks", "plot-run",
            "compare-runs", "check-compatibility", "analyse-study")

WATCH = """
import atexit, json, os
_importers = {}
class _Watch:
    def find_spec(self, name, path=None, target=None):
        top = name.partition(".")[0]
        if top not in _importers:
            frame = sys._getframe(1)
            while frame is not None and (frame.f_code.co_filename.startswith("<frozen importlib")
                                         or frame.f_code.co_filename.endswith("importlib/__init__.py")):
                frame = frame.f_back
            _importers[top] = frame.f_globals.get("__name__", "?") if frame is not None else "?"
sys.meta_path.insert(0, _Watch())
"""
REPORT = """
def _report():
    modules = {name: getattr(m, "__file__", None) for name, m in list(sys.modules.items())}
    with open(os.environ["IMPORT_REPORT"], "w") as f:
        json.dump({"modules": modules, "importers": _importers}, f)
atexit.register(_report)
"""


def _name(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def _core() -> set[str]:
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    return {_name(re.match(r"[A-Za-z0-9._-]+", r).group()) for r in project["dependencies"]}


def _imports(tmp_path: Path, command: str, args: list, **options) -> dict:
    report = tmp_path / f"{command}.json"
    env = {**__import__("os").environ, "IMPORT_REPORT": str(report)}
    result = run_console(command, args, before=WATCH, after=REPORT, env=env, **options)
    assert result.returncode == 0, result.stderr
    return json.loads(report.read_text())


def _named_by_our_modules(modules: dict) -> set[str]:
    """The top-level packages that an import statement of one of our loaded modules names."""
    named = set()
    for name, file in modules.items():
        if name.partition(".")[0] in OURS and file and file.endswith(".py"):
            for node in ast.walk(ast.parse(Path(file).read_text())):
                if isinstance(node, ast.Import):
                    named |= {alias.name.partition(".")[0] for alias in node.names}
                elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                    named.add(node.module.partition(".")[0])
    return named


def _distributions(tops: set[str]) -> set[str]:
    installed = importlib.metadata.packages_distributions()
    return {_name(d) for top in tops for d in installed.get(top, ())} - {"twolink-robust-fuzzy"}


def _direct(report: dict) -> set[str]:
    """The distributions our code imports itself (not those its dependencies import)."""
    tops = {name.partition(".")[0] for name in report["modules"]} - set(sys.stdlib_module_names)
    return _distributions(tops & _named_by_our_modules(report["modules"]))


def _extras_imported(report: dict) -> dict[str, str]:
    """{module of an extra: who imported it} of what was imported and is not allowed."""
    tops = {name.partition(".")[0] for name in report["modules"]}
    found = {}
    for top in tops & FORBIDDEN:
        found[top] = report["importers"].get(top, "?")
    return found


@pytest.fixture(scope="module")
def run_scenario_imports(tmp_path_factory, fmu2_path):
    tmp = tmp_path_factory.mktemp("imports")
    return _imports(tmp, "run-scenario", ["scenarios/fig11.toml", "--out", tmp / "fig11", "--fmu", fmu2_path,
                                          "--set", "run.duration=0.5"], tty_stderr=True)  # its progress bar too


def _builder_imports() -> set[str]:
    """The distributions the process that compiles a loop imports besides ours: what the import
    statements of controller/cosim/aot.py name (it imports our modules, which run-scenario
    imports too, and Numba)."""
    tree = ast.parse((REPO / "controller" / "cosim" / "aot.py").read_text())
    named = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            named |= {alias.name.partition(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            named.add(node.module.partition(".")[0])
    return _distributions(named - set(sys.stdlib_module_names) - set(OURS))


@pytest.fixture(scope="module")
def build_fmu_imports(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("imports")
    return _imports(tmp, "build-fmu", ["--fmi", "2", "--out", tmp / "build"])


def test_run_scenario_imports_nothing_of_an_extra(run_scenario_imports):
    assert _extras_imported(run_scenario_imports) == {}


def test_run_scenario_and_build_fmu_import_exactly_the_core_dependencies(run_scenario_imports,
                                                                          build_fmu_imports):
    imported = _direct(run_scenario_imports) | _direct(build_fmu_imports) | _builder_imports()
    assert "numba" not in {name.partition(".")[0] for name in run_scenario_imports["modules"]}
    core = _core()
    assert imported - core == set(), "imported but not a core dependency of pyproject.toml"
    assert core - imported == set(), "a core dependency of pyproject.toml that run-scenario does not import"


@pytest.mark.parametrize("command", COMMANDS)
def test_help_imports_nothing_beyond_the_core(command, tmp_path):
    report = _imports(tmp_path, command, ["--help"])
    assert _extras_imported(report) == {}
    tops = {name.partition(".")[0] for name in report["modules"]} - set(sys.stdlib_module_names)
    assert _distributions(tops) - _core() - {"setuptools"} == set()  # setuptools: its .pth's _distutils_hack
