"""A command whose extra is not installed says, in one line, which extra to install and exits
with status 2; run-scenario and build-fmu need none. Each case runs the command's console entry
in a fresh interpreter in which the extra's modules cannot be imported (a meta-path finder
refuses them), as when they are not installed."""

from __future__ import annotations

import importlib.metadata
import re
import tomllib

import pytest
from console_run import REPO, hide, run_console

from controller.cli_common import EXTRAS

# command -> (a module of its extra that is hidden, the command's arguments)
CASES = {
    "run-sweep": ("dask", ["scenarios/sweeps/smoke.toml", "--out", "{tmp}/sweep"]),
    "run-sweep distributed": ("distributed", ["scenarios/sweeps/smoke.toml", "--out", "{tmp}/sweep"]),
    "run-sweep [box]": ("SALib", ["scenarios/robustness/study.sweep.toml", "--out", "{tmp}/sweep"]),
    "analyse-study": ("SALib", ["{tmp}/study", "--out", "{tmp}/summary"]),
    "tune-fuzzy": ("cma", ["scenarios/tuned/fig13_fig19.tune.toml", "--out", "{tmp}/tune"]),
    "search-worst-case": ("cma", ["scenarios/robustness/box.toml", "--case", "robust", "--out", "{tmp}/worst"]),
    "plot-run": ("matplotlib", ["{tmp}/a-run", "--out", "{tmp}/plot.png"]),
    "plot-run --rerun": ("rerun", ["{tmp}/a-run", "--rerun"]),
    "compare-runs": ("pandas", ["{tmp}/a-run", "--csv", "{tmp}/table.csv"]),
    "run-notebooks": ("nbclient", ["--only", "paper_figures", "--out", "{tmp}/reports"]),
    "check-compatibility": ("ecospy", ["--out", "{tmp}/compatibility.md"]),
    "run-notebooks kernel": ("scipy", ["--only", "paper_figures", "--out", "{tmp}/reports"]),
    "run-scenario --live": ("foxglove", ["scenarios/fig11.toml", "--live", "--out", "{tmp}/run"]),
}
# Every module of every extra: what a core-only installation lacks.
EVERY_EXTRA = {m for _extra, imported, kernel in EXTRAS.values() for m in imported + kernel} | {
    "skfuzzy", "networkx", "IPython", "jupyter_core", "nbformat"}


def _name(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def _requirements(group: list[str]) -> set[str]:
    """The distributions of requirements, with those that an extra of theirs adds
    (dask[distributed]: dask and distributed)."""
    names = set()
    for requirement in group:
        name, extras = re.match(r"([A-Za-z0-9._-]+)(?:\[([^]]*)\])?", requirement).groups()
        names.add(_name(name))
        for extra in (extras or "").split(","):
            names |= {_name(re.match(r"[A-Za-z0-9._-]+", r).group())
                      for r in importlib.metadata.requires(name) or ()
                      if extra and re.search(rf"extra == ['\"]{extra}['\"]", r)}
    return names


def _closure(extra: str) -> set[str]:
    """The distributions an extra of pyproject.toml names, its references to other extras followed."""
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    names, todo, seen = set(), [extra], set()
    while todo:
        for requirement in project["optional-dependencies"][todo.pop()]:
            match = re.fullmatch(r"twolink-robust-fuzzy\[(.+)\]", requirement)
            if match:
                todo += [e for e in match.group(1).split(",") if e not in seen]
                seen.update(todo)
            else:
                names |= _requirements([requirement])
    return names


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_command_without_its_extra_names_the_extra_in_one_line_and_exits_2(case, tmp_path):
    # the EXTRAS entry: the command, or the command with an option that needs an extra of its own
    needs = max((k for k in EXTRAS if case == k or case.startswith(k + " ")), key=len)
    command = case.split()[0]
    hidden, args = CASES[case]
    extra = EXTRAS[needs][0]
    result = run_console(command, [a.format(tmp=tmp_path) for a in args], before=hide(hidden))
    assert result.returncode == 2, result.stderr
    assert "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith(f"{needs} needs the [{extra}] extra: pip install 'twolink-robust-fuzzy[{extra}]'")
    assert hidden in lines[0]
    assert result.stdout == "" and list(tmp_path.iterdir()) == []  # nothing written


def test_run_scenario_runs_without_any_extra(tmp_path, fmu2_path):
    result = run_console("run-scenario", ["scenarios/fig11.toml", "--out", tmp_path / "out", "--fmu", fmu2_path,
                                          "--set", "run.duration=0.2"], before=hide(*EVERY_EXTRA))
    assert result.returncode == 0, result.stderr
    assert {p.name for p in (tmp_path / "out").iterdir()} >= {
        "run.mcap", "scenario.toml", "summary.json", "timeseries.csv"}


def test_build_fmu_builds_without_any_extra(tmp_path):
    result = run_console("build-fmu", ["--fmi", "2", "--out", tmp_path], before=hide(*EVERY_EXTRA))
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "fmi2" / "TwoLinkArm.fmu").is_file()


def test_each_command_checks_for_modules_its_extra_installs():
    installed = importlib.metadata.packages_distributions()
    for command, (extra, imported, kernel) in EXTRAS.items():
        for module in imported + kernel:
            assert {_name(d) for d in installed[module]} & _closure(extra), (command, extra, module)


def test_the_test_extra_installs_every_extra_and_all_names_each():
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    extras = set(project["optional-dependencies"]) - {"all", "test"}
    assert "twolink-robust-fuzzy[all]" in project["optional-dependencies"]["test"]
    assert _closure("all") == set().union(*(_closure(e) for e in extras))
    assert {extra for extra, _imported, _kernel in EXTRAS.values()} <= extras
