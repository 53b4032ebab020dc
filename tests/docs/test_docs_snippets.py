"""Every code block of README.md and docs/*.md is run here as a user would run it, or is listed
below as not runnable, with the reason. A block that is neither fails
`test_every_snippet_is_run_or_listed_with_a_reason`, so a new snippet cannot go untested.

What "run" means for each kind of block:

- **shell** (every line starts with a command: `run-scenario`, `python`, ...): each command runs
  with bash in a fresh copy of the repository (its git files, the compiled loops, and `build/`
  holding this session's FMUs), with the package imported from that copy; it must exit 0, and a
  `# -> PATH` comment must name a path the command made. A block whose lines start with `$ `
  is a transcript: each command's output must be the lines that follow it.
- **python**: the block is a script, run with `python` in such a copy; it must exit 0.
- **toml**: parsed, then checked by the project's own loader for what it is: a scenario, part of
  one (merged into scenarios/fig19.toml), a sweep file, a tuning file, or a pyproject table.
- **output**: a block that shows what a command prints or writes is compared with what that
  command, run here, prints or writes (OUTPUTS).

Long commands are shortened by the tables below, never silently: SHORTENED (files of every
copy made shorter: sweeps, the tuning budget), REPLACED (a command run in another form) and
SETUP (what a block needs to exist first, e.g. the results a `plot-run` reads). The blocks run
in parallel under pytest-xdist, one copy each.
"""

from __future__ import annotations

import importlib.util
import os
import re
import shutil
import subprocess
import sys
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import pytest
import tomli_w

REPO = Path(__file__).resolve().parents[2]
PAGES = ["README.md", *sorted(str(p.relative_to(REPO)) for p in (REPO / "docs").glob("*.md"))]
COMMANDS = ("run-scenario", "plot-run", "compare-runs", "run-sweep", "tune-fuzzy", "search-worst-case", "run-notebooks", "analyse-study",
            "export-ssp", "build-fmu", "python", "python3", "dask", "OMSimulator", "ecos")
TIMEOUT_S = 900


# --- the blocks of the pages ------------------------------------------------------------------

@dataclass(frozen=True)
class Block:
    page: str
    line: int       # of its first line in the page, from 1
    lang: str       # the fence's info string ("" for an indented block)
    text: str

    nth: int = 1    # among the blocks of its page that start with the same line

    @property
    def key(self) -> str:
        """How the tables below name it: its page and first line (and "(2)" for the second block of
        the page that starts with that line)."""
        first = f"{self.page}: {self.text.splitlines()[0].strip()}"
        return first if self.nth == 1 else f"{first} ({self.nth})"


_FENCE = re.compile(r"^(\s*)(```+|~~~+)\s*(\S*)")
_LIST_ITEM = re.compile(r"^(\s*)([-*+]|\d+[.)])\s+")


def _indent(line: str) -> int:
    return len(line) - len(line.lstrip(" "))


def parse_blocks(page: str, text: str) -> list[Block]:
    """The fenced and indented code blocks of a Markdown page (CommonMark's rules, as far as our
    pages use them: an indented block follows a blank line and is indented 4 more than the text
    it belongs to, a list item's text included)."""
    lines, out = text.splitlines(), []
    i, blank_before, content = 0, True, 0
    while i < len(lines):
        line = lines[i]
        fence = _FENCE.match(line)
        if fence and not (blank_before and _indent(line) >= content + 4):
            indent, mark, lang = len(fence.group(1)), fence.group(2), fence.group(3)
            j, body = i + 1, []
            while j < len(lines) and not lines[j].strip().startswith(mark):
                body.append(lines[j][min(indent, _indent(lines[j])):])
                j += 1
            out.append(Block(page, i + 1, lang, "\n".join(body)))
            i, blank_before = j + 1, False
            continue
        if line.strip() and blank_before and _indent(line) >= content + 4:
            depth, j = content + 4, i
            while j < len(lines) and (not lines[j].strip() or _indent(lines[j]) >= depth):
                j += 1
            while not lines[j - 1].strip():
                j -= 1
            out.append(Block(page, i + 1, "", "\n".join(l[depth:] for l in lines[i:j])))
            i, blank_before = j, False
            continue
        if line.strip():
            item = _LIST_ITEM.match(line)
            if item:
                content = len(item.group(0))
            elif _indent(line) < content:
                content = 0 if _indent(line) == 0 else content
        blank_before = not line.strip()
        i += 1
    return out


def all_blocks() -> list[Block]:
    out, seen = [], {}
    for page in PAGES:
        for b in parse_blocks(page, (REPO / page).read_text(encoding="utf-8")):
            seen[b.key] = seen.get(b.key, 0) + 1
            out.append(Block(b.page, b.line, b.lang, b.text, seen[b.key]))
    return out


def kind(block: Block) -> str:
    """shell, python, toml or other (other blocks must be listed in NOT_RUNNABLE or OUTPUTS)."""
    first = block.text.lstrip().split(None, 1)[0] if block.text.strip() else ""
    if block.lang == "python" or (block.lang == "" and first in ("from", "import")):
        return "python"
    if block.lang == "toml" or (block.lang == "" and _toml_like(block.text)):
        return "toml"
    if block.lang in ("", "sh", "bash", "console") and block.text.lstrip().startswith("$ "):
        return "shell"  # a transcript: commands and what they print
    if block.lang in ("", "sh", "bash", "console") and all(
            _command_line(line) for line in block.text.splitlines() if line.strip() and line[0] != " "):
        return "shell"
    return "other"


def _toml_like(text: str) -> bool:
    first = next((l for l in text.splitlines() if l.strip() and not l.startswith("#")), "")
    return first.startswith("[") and first.rstrip().endswith("]")


def _command_line(line: str) -> bool:
    word = line.split(None, 1)[0]
    return word in COMMANDS or word == "$"


def commands(block: Block) -> list[tuple[str, str | None, list[str]]]:
    """(command, the path its `# -> PATH` comment names or None, the output a transcript gives)
    of a shell block; a line indented under a command continues it."""
    out: list[tuple[str, str | None, list[str]]] = []
    transcript = block.text.lstrip().startswith("$ ")
    for line in block.text.splitlines():
        if not line.strip():
            continue
        if transcript and not line.startswith("$ "):
            out[-1][2].append(line)
            continue
        text = line[2:] if transcript else line
        if line.startswith(" ") and out:  # a continuation
            command, target, expected = out.pop()
            out.append((f"{command} {_code(text)}".strip(), target, expected))
            continue
        target = re.search(r"#\s*->\s*(\S+)", text)
        out.append((_code(text), target.group(1) if target else None, []))
    return out


def _code(line: str) -> str:
    """The line without its trailing comment (a `#` after a space, outside quotes)."""
    return re.sub(r"\s+#(?=(?:[^'\"]*['\"][^'\"]*['\"])*[^'\"]*$).*$", "", line).strip()


# --- what is not run, and how what is run is shortened ------------------------------------------

_LIVE = ("waits for a Foxglove client, then runs for as long as the run lasts in wall-clock time "
         "(tests/cosim/test_live.py runs a live run with a WebSocket client)")
# Commands (wherever they appear) and blocks (by Block.key) that are not run, with the reason.
NOT_RUNNABLE = {
    # commands
    "python -m pytest -n 2": "the test suite itself, of which this test is part; .ci/run runs it",
    "run-sweep scenarios/sweeps/fig11_gains.toml --scheduler tcp://HOST:8786":
        "needs a Dask scheduler on another host (tests/sweep/test_sweep_runs.py runs a sweep on a "
        "scheduler and worker started as separate processes)",
    "run-sweep scenarios/sweeps/fig11_gains.toml --scheduler tcp://host:8786": "needs a Dask scheduler on another host",
    "tune-fuzzy scenarios/tuned/fig13_fig19.tune.toml --scheduler tcp://host:8786": "needs a Dask scheduler on another host",
    "run-notebooks": "the full runs of all seven notebooks take far longer than the suite may; the README's "
                     "`run-notebooks --quick` runs here (REPLACED), and tests/analysis/test_notebooks_execute.py "
                     "executes every notebook in quick mode",
    "dask scheduler": "starts a scheduler that runs until it is stopped, on another host",
    "dask worker tcp://HOST:8786 --nthreads 1 --preload controller.sweep.executor":
        "needs a scheduler on another host (tests/sweep/test_sweep_runs.py starts one with this preload)",
    "run-sweep SWEEP.toml --scheduler tcp://HOST:8786": "a synopsis, on a scheduler on another host",
    "OMSimulator --stopTime=10 results/ssp/fig19.ssp": "OMSimulator is not installed (docs/ssp.md: its pip "
                                                       "package downloads its binaries while it installs)",
    "build-fmu [--fmi 2|3|all] [--out DIR]": "a synopsis",
    "docs/commands.md: check-compatibility [--out FILE] [--fmus DIR] [--quiet]":
        "a synopsis; tests/compatibility/test_compatibility.py runs the command",
    "run-scenario SCENARIO.toml [--out DIR] [--fmu PATH] [--fmi 2|3] [--set KEY=VALUE]... [--engine "
    "master|libcosim|ecos] [--master compiled|python] [--quiet] "
    "[--live [--live-port N] [--live-wait SECONDS] [--realtime [FACTOR]]]": "a synopsis",
    "run-scenario scenarios/fig19.toml --live --realtime": _LIVE,
    "run-scenario scenarios/fig4.toml --live --realtime 0.25": _LIVE,
    "run-scenario scenarios/fig19.toml --live --live-port 9000": _LIVE,
    "export-ssp SCENARIO.toml [--out DIR] [--fmi 2|3] [--set KEY=VALUE]... [--container]": "a synopsis",
    "run-sweep SWEEP.toml [--out DIR] [--scheduler ADDRESS] [--workers N] [--fmu PATH] "
    "[--logs all|I,J,...]... [--retry-failed] [--no-progress]": "a synopsis",
    "run-sweep SWEEP.toml [--out DIR] [--scheduler ADDRESS] [--workers N] [--fmu PATH] "
    "[--logs all|I,J,...] [--retry-failed] [--no-progress] [--version]": "a synopsis",
    "tune-fuzzy TUNE.toml [--scheduler ADDRESS] [--workers N] [--out DIR]": "a synopsis",
    "search-worst-case BOX.toml --case NAME [--evaluations N] [--batch N] [--metric max_abs_e|ss_max_abs_e] "
    "[--seed S] [--sigma0 F] [--scheduler ADDRESS] [--workers N] [--out DIR]": "a synopsis",
    "analyse-study RESULTS_DIR [--out DIR]": "a synopsis",
    "run-notebooks [--quick] [--only NAME]... [--notebooks DIR] [--out DIR] [--timeout S]": "a synopsis",
    "plot-run RESULT_DIR... [--out FILE]": "a synopsis",
    "plot-run RESULT_DIR [--animate [--speed X] [--fps N] [--at T]] [--rerun] [--out FILE]": "a synopsis",
    "compare-runs RESULT_DIR... [--csv FILE] [--markdown FILE]": "a synopsis",
    # blocks
    "docs/controller-fmu.md: build/fmi2/ArmController.fmu      build/fmi3/ArmController.fmu":
        "two file names, not a command (build-fmu writes them; tests/conftest.py builds them for the suite)",
    "docs/extending-signals.md: Signal(name, unit, source, topic, description, note=\"\", summary=())":
        "the signature of a table row, not a program",
    "docs/extending-signals.md: Signal(\"sigma1\", \"rad/s\", \"law\", \"/arm/desired\", \"sliding variable of joint 1\",":
        "a row to insert into controller/signals.py; tests/cosim/test_logged_signals.py makes that change in a "
        "copy of the package and runs it",
    "docs/extending-signals.md: S_SIGMA1 = _S[\"sigma1\"]":
        "lines to insert into controller/laws/_common.py and robust.py (tests/cosim/test_logged_signals.py)",
    "docs/extending-signals.md: Signal(\"ddq1\", \"rad/s^2\", \"plant\", \"/arm/joint_state\", \"joint acceleration 1 at t_k\"),":
        "a row to insert into controller/signals.py",
    "docs/extending-signals.md: from controller.laws.base import SIGNAL_NAMES":
        "the end of a law's signals() method (it returns), not a script",
    "docs/extending.md: tau = G(q) - Kp e - Kd e',   e = q - qd,": "an equation",
    "docs/extending.md: class PDGravityConfig(Section):":
        "an excerpt of tests/plugins/pd_gravity_law.py (`...` elides the rest; "
        "test_the_plug_in_law_excerpt_is_the_plug_in_s_code checks the lines shown)",
    "docs/extending.md: # entry_points.txt": "a file's content (INI, not TOML), which "
                                             "tests/cosim/test_cosim_extending.py writes",
    "docs/extending.md: s = t / T,  d = end - start,": "equations",
    "docs/fmu.md: M(q) q'' + C(q, q') q' + G(q) + f(q') + d(t) = tau": "an equation",
    "docs/fmu.md: f_i = fv_i dq_i + (fc_i + (fs_i - fc_i) exp(-(dq_i / v_s)^2)) tanh(dq_i / v_t)": "an equation",
    "docs/fmu.md: d_i = d_c_i + d_a_i sin(d_w_i t) + d_b_i sin(d_v_i t) + d_ext_i": "an equation",
    "docs/fmu.md: y_k,i = Q(x_k,i + s_i z_k,i ; r_i)            s = (q_noise_std, q_noise_std, dq_noise_std, "
    "dq_noise_std)": "the measurement's equations",
    "docs/fmu.md: |x_ME - x_CS| <= 2 S(t) rtol (1 + max |x_i|) + e_RK4(t)": "an inequality, the error budget of "
                                                                           "tests/fmu/test_fmu_model_exchange.py",
    "docs/formats.md: description = \"...\"": "an outline of a scheduler file (`...` elides centres and rows; "
                                               "controller/fuzzy/table1.toml is a whole one)",
    "docs/paper.md: M(q) q'' + C(q, q') q' + G(q) + f(q, q') + d(t) = tau": "an equation",
    "docs/paper.md: pi1 = m1 lc1^2 + m2 l1^2 + I1     pi2 = m2 lc2^2 + I2     pi3 = m2 l1 lc2": "equations",
    "docs/paper.md: M = [[pi1 + pi2 + 2 pi3 c2,  pi2 + pi3 c2],": "equations",
    "docs/paper.md: row 1: [a1, a1 + a2, c2 (2 a1 + a2) - s2 (q2' v1 + q1' v2 + q2' v2), g c1, g c1, g c12]": "equations",
    "docs/paper.md: e    = q - qd": "equations",
    "docs/paper.md: tau = Y(q, q', qr', qr'') (pi0 + u) - K sigma": "equations",
    "docs/paper.md: tau = Y (pi0 + u_p) - f_hat + d_hat + u_d - K sigma                    (eq. 8)": "an equation",
    "docs/paper.md: f_hat_i = beta^2 alpha arctan(z_i) / (z_i^2 + 1)                         (eq. 13)": "equations",
    "README.md: pip install '.[plots]'      # plot-run, compare-runs (pandas, matplotlib)":
        "installs packages; tests/console/test_extras.py checks that each command names its extra and "
        "that all names every one",
    "docs/robustness-search.md: for case in robust adaptive table1 best_fixed tuned box_tuned box_fixed; do":
        "the fourteen searches of the table, about 20 minutes on 2 workers; docs/commands.md's search-worst-case "
        "runs here shortened (REPLACED), tests/robustness/test_worst_case.py checks a search against a grid and "
        "tests/robustness/test_committed_worst.py reruns every file this loop's table holds",
    "docs/sweeps-cli.md: results/smoke: 4 points, 4 done before, 0 run now (0 ok, 0 diverged, 0 failed)":
        "example output of reruns with failed points; tests/sweep/test_sweep_runs.py checks these lines",
}

# ecos's command-line binary, inside ecospy's wheel
ECOS = Path(importlib.util.find_spec("ecospy").origin).parent / "binaries" / "ecos"

# A command run in another form here: original -> (what runs, why).
REPLACED = {
    "python3 -m venv .venv && . .venv/bin/activate && pip install -e '.[test]' && run-scenario scenarios/fig19.toml":
        ("run-scenario scenarios/fig19.toml",
         "the venv and the install are what .ci/run does before the suite, whose venv runs this test"),
    "ecos simulate --path results/ssp/fig19.ssp --parameterSet fig19 --stopTime 10 --stepSize 1e-4":
        (f"cp {ECOS} ./ecos && chmod +x ./ecos && "
         "./ecos simulate --path results/ssp/fig19.ssp --parameterSet fig19 --stopTime 0.2 --stepSize 1e-4",
         "`ecos` is the binary in ecospy's wheel, which ships it without the execute bit and puts it on no "
         "PATH (docs/ssp.md says so); 0.2 s of the 10"),
    "search-worst-case scenarios/robustness/box.toml --case table1 --evaluations 401 --workers 2":
        ("search-worst-case scenarios/robustness/box.toml --case table1 --evaluations 9 --batch 4 --workers 2",
         "9 of the 401 evaluations: the search and its files are the same"),
    "run-notebooks --quick":
        ("run-notebooks --quick --only gain_sweep",
         "one notebook (its quick form took 33 s on a shared machine) instead of six (6 min 52 s); where "
         "the results go is the same"),
}

# Files made shorter in every copy (dotted TOML keys set; "grid: N" keeps N values per axis).
SHORTENED = {
    "scenarios/sweeps/fig11_gains.toml": {"fixed.run.duration": 0.05, "grid": 2},
    "scenarios/sweeps/fixed_gains_fig13.toml": {"fixed.run.duration": 0.05, "grid": 2},
    "scenarios/sweeps/fixed_gains_fig19.toml": {"fixed.run.duration": 0.05, "grid": 2},
    "scenarios/sweeps/fixed_gains_fig13_fine.toml": {"fixed.run.duration": 0.05, "grid": 2},
    "scenarios/sweeps/fixed_gains_fig19_fine.toml": {"fixed.run.duration": 0.05, "grid": 2},
    "scenarios/tuned/fig13_fig19.tune.toml": {"budget.evaluations": 3, "budget.batch": 2},
    "scenarios/robustness/box_tuned.tune.toml": {"sample.n": 2, "budget.evaluations": 3, "budget.batch": 2},
    "scenarios/robustness/box_fixed.tune.toml": {"sample.n": 2, "budget.evaluations": 3, "budget.batch": 2},
    "scenarios/robustness/heldback.sweep.toml": {"box.n": 2, "fixed.run.duration": 0.05},
    # 13 samples of 0.05 s instead of 13,312 of 0.8 s, the three cases
    "scenarios/robustness/heldback_study.sweep.toml": {"box.n": 1, "fixed.run.duration": 0.05,
                                                       "fixed.run.settling_time": 0.025},
    # 13 samples of 0.05 s instead of 13,312 of 1 s, every case
    "scenarios/robustness/study.sweep.toml": {"box.n": 1, "fixed.run.duration": 0.05,
                                              "fixed.run.settling_time": 0.025},
}


@dataclass(frozen=True)
class Setup:
    """What a block needs before it runs: `runs`, scenario files run as they are into results/;
    `commands`, run first; `files`, dotted keys set in files of the copy (shortening the runs)."""

    runs: tuple[str, ...] = ()
    commands: tuple[str, ...] = ()
    files: dict = field(default_factory=dict)


SSP_SHORT = {"scenarios/fig19.toml": {"run.duration": 0.2}}   # the folder names stay those of the page
# The runs that plot-run --animate and --rerun show: 1 s, 25 frames of film instead of 250.
ARM_SHORT = {f"scenarios/{name}.toml": {"run.duration": 1.0} for name in ("fig12", "fig13", "fig19")}

SETUP = {
    "README.md: plot-run results/fig19                  # errors, torques, estimates, gains -> results/fig19/plot.png":
        Setup(runs=("fig19", "fig9", "fig11")),
    "docs/commands.md: run-scenario scenarios/fig19.toml && plot-run results/fig19":
        Setup(files=ARM_SHORT, commands=("run-scenario scenarios/fig12.toml", "run-scenario scenarios/fig13.toml")),
    "docs/commands.md: compare-runs results/fig9 results/fig11": Setup(runs=("fig9", "fig11")),
    "docs/formats.md: import numpy as np": Setup(runs=("fig19",)),
    "docs/formats.md: import pandas as pd": Setup(commands=("run-sweep scenarios/sweeps/fig11_gains.toml",)),
    "docs/formats.md: import pandas as pd (2)": Setup(commands=("tune-fuzzy scenarios/tuned/fig13_fig19.tune.toml",)),
    "docs/fmu.md: python -m fmpy compile TwoLinkArm.fmu": Setup(commands=("cp build/fmi2/TwoLinkArm.fmu .",)),
    "docs/looking-at-results.md: run-scenario scenarios/fig19.toml               # -> results/fig19/":
        Setup(runs=("fig5",)),
    "docs/looking-at-results.md: compare-runs results/fig5 results/fig17 results/fig19": Setup(runs=("fig5", "fig17", "fig19")),
    "docs/looking-at-results.md: $ plot-run results/nothing_here": Setup(runs=("fig19",)),
    "docs/looking-at-results.md: from controller.viewing import open_results, plot_runs, save_figure, compare_runs":
        Setup(runs=("fig13", "fig19")),
    "docs/viewing.md: run-scenario scenarios/fig19.toml                                   # -> results/fig19/":
        Setup(files=ARM_SHORT),
    "docs/viewing.md: plot-run results/fig19 --rerun                                      # -> results/fig19/arm.rrd":
        Setup(files=ARM_SHORT, commands=("run-scenario scenarios/fig19.toml",)),
    "docs/viewing.md: from rerun.chunk import RrdReader":
        Setup(files=ARM_SHORT, commands=("run-scenario scenarios/fig19.toml", "plot-run results/fig19 --rerun")),
    "docs/ssp.md: run-scenario scenarios/fig19.toml --engine libcosim": Setup(files=SSP_SHORT),
    "docs/ssp.md: run-scenario scenarios/fig19.toml --engine ecos": Setup(files=SSP_SHORT),
    "docs/ssp.md: from fmpy.ssp.simulation import simulate_ssp": Setup(commands=("export-ssp scenarios/fig19.toml",)),
    "docs/ssp.md: import numpy as np": Setup(files=SSP_SHORT, commands=("export-ssp scenarios/fig19.toml --container",)),
    "docs/ssp.md: export-ssp scenarios/fig19.toml --fmi 3                   # -> results/ssp/fig19.ssp":
        Setup(files=SSP_SHORT),
    "docs/ssp.md: run-scenario scenarios/fig19.toml --set run.exchange=jacobi --set run.clock=nanoseconds":
        Setup(files=SSP_SHORT, commands=("run-scenario scenarios/fig19.toml --engine libcosim",)),
}


def _same_bytes(*names: str) -> Callable[[Path], None]:
    def check(copy: Path) -> None:
        a, b = (copy / n for n in names)
        assert a.read_bytes() == b.read_bytes(), f"{a} and {b} differ"
    return check


def _first_run_builds_fmi2_only(copy: Path) -> None:
    assert (copy / "build" / "fmi2" / "TwoLinkArm.fmu").is_file()
    assert not (copy / "build" / "fmi3").exists()
    assert sorted(p.name for p in (copy / "results" / "fig19").iterdir()) == [
        ".twolink-written.json", "run.mcap", "scenario.toml", "summary.json", "timeseries.csv"]


def _quick_runs_stay_in_results_quick(copy: Path) -> None:
    assert sorted(p.name for p in (copy / "results").iterdir()) == [".gitkeep", "quick"]
    assert (copy / "results" / "quick" / "reports" / "gain_sweep.html").is_file()


def _layout_unchanged(copy: Path) -> None:
    assert (copy / "docs" / "foxglove-layout.json").read_text() == (REPO / "docs" / "foxglove-layout.json").read_text()


# Checks after a command (by its text) beyond its exit status and `# -> PATH`.
AFTER = {
    "python3 -m venv .venv && . .venv/bin/activate && pip install -e '.[test]' && run-scenario scenarios/fig19.toml":
        _first_run_builds_fmi2_only,
    "run-notebooks --quick": _quick_runs_stay_in_results_quick,
    "compare-runs results/fig19-a56f2faf results/fig19-run.clock=nanoseconds,run.exchange=jacobi": (
        lambda copy: [_same_bytes(f"results/fig19-a56f2faf/{n}", f"results/fig19-run.clock=nanoseconds,run.exchange=jacobi/{n}")(copy)
                      for n in ("timeseries.csv", "run.mcap")]),
    "python -m controller.viewing.foxglove > docs/foxglove-layout.json": _layout_unchanged,
    "ecos simulate --path results/ssp/fig19.ssp --parameterSet fig19 --stopTime 10 --stepSize 1e-4":
        lambda copy: (copy / "fig19.csv").is_file() or pytest.fail("ecos wrote no fig19.csv"),
    "compare-runs results/fig* --markdown table.md": lambda copy: (copy / "table.md").is_file() or pytest.fail("no table.md"),
}
# The README's first command starts without build/: it is the one that builds the FMU.
FRESH_BUILD = {"README.md: python3 -m venv .venv && . .venv/bin/activate && pip install -e '.[test]' && run-scenario scenarios/fig19.toml"}

# What a python block must print (stdout and stderr together), by Block.key.
PRINTS = {
    # quiet: FMI Library's log is off, only the snippet's own line
    "docs/fmu.md: from libcosimpy.CosimExecution import CosimExecution":
        ["6.402272727272658e-08 -2.3363181818181606e-07"],
    # Model Exchange with CVode beside Co-Simulation: the difference the page states
    "docs/fmu.md: import numpy as np": ["2.4e-07"],
}


@dataclass(frozen=True)
class Output:
    """A block that shows output: the command that makes it, and where the output goes."""

    command: str
    where: str = "output"   # "output" (its stdout and stderr: the block's lines, in order, among them)
                            # or a file of the copy that must start with the block's lines


OUTPUTS = {
    "docs/extending.md: scenarios/fig9.toml: controller.law: law 'robust' does not use controller.eps_d, "
    "controller.friction_gain, controller.alpha, controller.beta, controller.lambda, controller.b1: dropped":
        Output("run-scenario scenarios/fig9.toml --set controller.law=robust --quiet"),
    "docs/results.md: # overrides of scenarios/fig9.toml (already in the values below):":
        Output("run-scenario scenarios/fig9.toml --set run.duration=2.0 --quiet",
               "results/fig9-run.duration=2.0/scenario.toml"),
    "docs/sweeps-cli.md: scenarios/sweeps/smoke.toml: --fmu: broken.fmu is not a readable FMU (File is not a zip file)":
        Output("echo broken > broken.fmu; run-sweep scenarios/sweeps/smoke.toml --fmu broken.fmu; "
               "cp build/fmi3/TwoLinkArm.fmu .; run-sweep scenarios/sweeps/smoke.toml --fmu TwoLinkArm.fmu; "
               "sed 's/^\\[grid\\]/[grdi]/' scenarios/sweeps/smoke.toml > scenarios/sweeps/x.toml; "
               "run-sweep scenarios/sweeps/x.toml; "
               "sed 's/controller.alpha/controller.alfa/' scenarios/sweeps/smoke.toml > scenarios/sweeps/x.toml; "
               "run-sweep scenarios/sweeps/x.toml; "
               "DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT=2s run-sweep scenarios/sweeps/smoke.toml "
               "--scheduler tcp://127.0.0.1:1"),
    "docs/results.md: scenarios/fig19.toml: --out: mydata holds files that run-scenario did not write (thesis.tex); "
    "give a new or empty folder, or an earlier result of run-scenario":
        Output("mkdir mydata; echo 'my thesis' > mydata/thesis.tex; run-scenario scenarios/fig19.toml --out mydata"),
}


# --- the copies ---------------------------------------------------------------------------------

def _tracked_files() -> list[str]:
    listed = subprocess.run(["git", "ls-files"], cwd=REPO, capture_output=True, text=True)
    if listed.returncode == 0:
        return [n for n in listed.stdout.splitlines() if (REPO / n).is_file()]
    return [str(p.relative_to(REPO)) for p in REPO.rglob("*")
            if p.is_file() and not {".venv", ".git", "__pycache__", "build", "results"} & set(p.parts)]


def _set_keys(path: Path, changes: dict) -> None:
    """Dotted keys set in a TOML file; "grid": N keeps N values of each grid axis."""
    data = tomllib.loads(path.read_text())
    for dotted, value in changes.items():
        if dotted == "grid":
            for axis, values in data["grid"].items():  # a list, or a range {start, stop, num | step}
                data["grid"][axis] = values[:value] if isinstance(values, list) else {
                    "start": values["start"], "stop": values["stop"], "num": value}
            continue
        # a sweep's [fixed] keys are themselves dotted ("run.duration"): split at the first dot only there
        head, _, rest = dotted.partition(".")
        if head == "fixed":
            data.setdefault("fixed", {})[rest] = value
        else:
            table = data
            *parents, last = dotted.split(".")
            for name in parents:
                table = table.setdefault(name, {})
            table[last] = value
    path.write_text(tomli_w.dumps(data))


def _warm_compiled_loops(fmu: Path, logs: Path) -> None:
    """Build (or load) the compiled loops once, so that the copies find them: the same sources, so
    the same fingerprints, in the same cache folder. The compiled and the Python loop, all three
    laws, the logs (their writer process)."""
    from controller.cosim import run_scenario
    from controller.cosim.scenario import load_scenario, override

    for name, master, out in (("fig19", "compiled", logs), ("fig19", "python", None), ("fig4", "python", None),
                              ("fig11", "python", None)):
        scenario = override(load_scenario(REPO / "scenarios" / f"{name}.toml"), {"run.duration": 0.01})
        run_scenario(scenario, out, fmu_path=fmu, logs=out is not None, master=master)


@pytest.fixture(scope="session")
def template(tmp_path_factory, plant_fmus, controller_fmus) -> Path:
    """A copy of the repository as a user's checkout after `build-fmu`, shortened (SHORTENED)."""
    root = tmp_path_factory.mktemp("docs-template") / "repo"
    _warm_compiled_loops(plant_fmus[2], root.parent / "warm")
    for name in _tracked_files():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(REPO / name, root / name)
    for cache in (*REPO.glob("controller/**/__pycache__"), *REPO.glob("fmu_src/**/__pycache__")):
        shutil.copytree(cache, root / cache.relative_to(REPO), dirs_exist_ok=True)
    for version in (2, 3):  # newer than the sources: ensure_fmu takes them as they are
        (root / "build" / f"fmi{version}").mkdir(parents=True)
        shutil.copy(plant_fmus[version], root / "build" / f"fmi{version}" / "TwoLinkArm.fmu")
        shutil.copy(controller_fmus[version], root / "build" / f"fmi{version}" / "ArmController.fmu")
    for name, changes in SHORTENED.items():
        _set_keys(root / name, changes)
    # the results the blocks' Setup.runs name, run once here as the files are and copied into each copy
    names = sorted({name for setup in SETUP.values() for name in setup.runs})
    script = ("import sys\nfrom controller.cosim import run_scenario\n"
              "for name in sys.argv[2:]:\n    run_scenario(f'scenarios/{name}.toml', f'{sys.argv[1]}/{name}')\n")
    _ok(subprocess.run([sys.executable, "-c", script, str(_runs(root)), *names], cwd=root, env=_env(root),
                       capture_output=True, text=True, timeout=TIMEOUT_S), f"the setup runs {names}")
    return root


def _runs(template: Path) -> Path:
    """Where the template keeps the results that Setup.runs copy into a block's copy."""
    return template.parent / "runs"


def _copy(template: Path, where: Path, fresh_build: bool = False) -> Path:
    copy = where / "repo"
    ignore = (lambda folder, names: ["build"] if Path(folder) == template else []) if fresh_build else None
    shutil.copytree(template, copy, symlinks=True, ignore=ignore)
    return copy


def _env(copy: Path, extra_path: tuple[str, ...] = ()) -> dict:
    env = {k: v for k, v in os.environ.items()
           if k not in ("ARM_RESULTS_DIR", "ARM_QUICK", "ARM_FMU_PATH", "DASK_SCHEDULER_ADDRESS")}
    env["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), env.get("PATH", "")])
    env["PYTHONPATH"] = os.pathsep.join([*extra_path, str(copy)])
    env.update(MPLBACKEND="agg", PYTHONWARNINGS="ignore")
    return env


def _bash(command: str, copy: Path, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(["bash", "-c", command], cwd=copy, env=env or _env(copy), capture_output=True,
                          text=True, timeout=TIMEOUT_S)


def _ok(done: subprocess.CompletedProcess, what: str) -> None:
    assert done.returncode == 0, f"{what}: exit {done.returncode}\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"


def _prepare(block: Block, copy: Path, template: Path) -> None:
    setup = SETUP.get(block.key, Setup())
    for name, changes in setup.files.items():
        _set_keys(copy / name, changes)
    for name in setup.runs:  # as `run-scenario scenarios/<name>.toml` writes it
        shutil.copytree(_runs(template) / name, copy / "results" / name)
    for command in setup.commands:
        _ok(_bash(command, copy), f"setup: {command}")


# --- the tests ------------------------------------------------------------------------------------

BLOCKS = all_blocks()


def _runnable(block: Block) -> bool:
    if block.key in NOT_RUNNABLE or block.key in OUTPUTS or kind(block) == "other":
        return False
    if kind(block) == "shell":
        return any(c not in NOT_RUNNABLE for c, _, _ in commands(block))
    return True


RUN = [b for b in BLOCKS if _runnable(b) or b.key in OUTPUTS]


def test_every_snippet_is_run_or_listed_with_a_reason():
    untested = []
    for block in BLOCKS:
        if block.key in NOT_RUNNABLE or block.key in OUTPUTS:
            continue
        if kind(block) == "other":
            untested.append(f"{block.page}:{block.line}: neither shell, python nor toml: {block.key!r}")
    assert not untested, ("snippets neither run nor listed in NOT_RUNNABLE or OUTPUTS:\n" + "\n".join(untested))


def test_every_entry_of_the_tables_names_a_snippet_of_the_pages():
    keys = {b.key for b in BLOCKS}
    texts = {c for b in BLOCKS if kind(b) == "shell" for c, _, _ in commands(b)}
    stale = [k for k in (*NOT_RUNNABLE, *REPLACED, *AFTER) if k not in keys and k not in texts]
    stale += [k for k in (*SETUP, *OUTPUTS, *PRINTS, *FRESH_BUILD) if k not in keys]
    assert not stale, f"entries naming no snippet (a page changed?): {stale}"


def test_the_parser_finds_the_blocks_mistune_finds():
    """Our parser against a real Markdown parser (mistune, which nbconvert brings)."""
    mistune = pytest.importorskip("mistune")
    parse = mistune.create_markdown(renderer=None)

    def codes(tokens):
        for token in tokens:
            if token["type"] == "block_code":
                yield token["raw"].rstrip("\n")
            yield from codes(token.get("children") or [])

    for page in PAGES:
        text = (REPO / page).read_text(encoding="utf-8")
        assert [b.text for b in parse_blocks(page, text)] == list(codes(parse(text))), page


def test_the_plug_in_law_excerpt_is_the_plug_in_s_code():
    block = next(b for b in BLOCKS if b.key == "docs/extending.md: class PDGravityConfig(Section):")
    source = (REPO / "tests" / "plugins" / "pd_gravity_law.py").read_text()
    missing = [line for line in block.text.splitlines() if line.strip() not in ("", "...") and line not in source]
    assert not missing, missing


@pytest.mark.parametrize("block", RUN, ids=[f"{b.page}:{b.line}" for b in RUN])
def test_snippet_runs(block, template, tmp_path):
    copy = _copy(template, tmp_path, fresh_build=block.key in FRESH_BUILD)
    _prepare(block, copy, template)
    if block.key in OUTPUTS:
        _check_output(block, OUTPUTS[block.key], copy)
    elif kind(block) == "shell":
        _run_shell(block, copy)
    elif kind(block) == "python":
        _run_python(block, copy)
    else:
        _check_toml(block, copy)


def _run_shell(block: Block, copy: Path) -> None:
    for command, target, expected in commands(block):
        if command in NOT_RUNNABLE:
            continue
        ran = REPLACED.get(command, (command, ""))[0]
        done = _bash(ran, copy)
        if expected:  # a transcript: the lines it shows
            assert (done.stdout + done.stderr).splitlines() == expected, f"{ran}: {done.stdout}{done.stderr}"
            continue
        _ok(done, ran)
        if target is not None:
            assert (copy / target).exists(), f"{ran}: made no {target}"
        if command in AFTER:
            AFTER[command](copy)


def _run_python(block: Block, copy: Path) -> None:
    (copy / "snippet.py").write_text(block.text + "\n")
    done = subprocess.run([sys.executable, "snippet.py"], cwd=copy, env=_env(copy), capture_output=True,
                          text=True, timeout=TIMEOUT_S)
    _ok(done, f"{block.page}:{block.line}")
    if block.key in PRINTS:
        assert (done.stdout + done.stderr).splitlines() == PRINTS[block.key]


def _check_output(block: Block, output: Output, copy: Path) -> None:
    done = _bash(output.command, copy)
    shown = block.text.splitlines()
    if output.where == "output":
        lines = (done.stdout + done.stderr).splitlines()
        assert [l for l in lines if l in shown] == shown, f"{output.command}: {done.stdout}{done.stderr}"
    else:
        _ok(done, output.command)
        assert (copy / output.where).read_text().splitlines()[:len(shown)] == shown


def _check_toml(block: Block, copy: Path) -> None:
    """The project's loader for what the block is, on a file written where the block says it lives."""
    from controller.cosim.scenario import load_scenario
    from controller.sweep.points import resolve_points
    from controller.sweep.spec import load_sweep_file
    from controller.tuning.spec import load_tuning_file

    data = tomllib.loads(block.text)
    if "factors" in data:  # a box file (docs/robustness.md): beside the committed one
        from controller.robustness.box import load_box

        path = copy / "scenarios" / "robustness" / "doc.box.toml"
        path.write_text(block.text)
        load_box(path)
        return
    if "box" in data:  # a sweep of a box: every case on the samples, each validated as a scenario
        path = copy / "scenarios" / "robustness" / "doc.sweep.toml"
        path.write_text(block.text)
        spec = load_sweep_file(path)
        assert len(resolve_points(spec)) == spec.box_n * (spec.box.dimension + 2) * len(spec.box_cases)
        return
    if "project" in data:  # a pyproject.toml table: its entry point names an object
        (entry,) = data["project"]["entry-points"]["twolink.laws"].values()
        assert re.fullmatch(r"[\w.]+:\w+", entry)
        return
    if "base" in data:
        path = copy / "scenarios" / "sweeps" / "doc.toml"
        path.write_text(block.text)
        assert len(resolve_points(load_sweep_file(path))) == 42   # 2 x 21, each validated as a scenario
        return
    if "scenarios" in data or "sample" in data:  # a tuning file (a sample's box beside the study's)
        path = copy / "scenarios" / ("robustness" if "sample" in data else "tuned") / "doc.tune.toml"
        path.write_text(block.text)
        load_tuning_file(path)
        return
    law = data.get("controller", {}).get("law")
    if law == "pd_gravity":  # a plug-in's scenario: run it with the plug-in installed (as pip would)
        _run_plugin_scenario(block, copy)
        return
    path = copy / "scenarios" / "doc.toml"
    if law is None:  # a part of a scenario: merged into Fig. 19's
        merged = tomllib.loads((copy / "scenarios" / "fig19.toml").read_text())
        for table, keys in data.items():
            merged.setdefault(table, {}).update(keys)
            if table == "trajectory":
                merged[table] = keys
        path.write_text(tomli_w.dumps(merged))
    else:
        path.write_text(block.text)
    load_scenario(path)


def _run_plugin_scenario(block: Block, copy: Path) -> None:
    site = copy / "site"
    info = site / "twolink_pd_gravity-0.1.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: twolink-pd-gravity\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[twolink.laws]\npd_gravity = pd_gravity_law:PDGravityLaw\n")
    (copy / "pd.toml").write_text(block.text)
    env = _env(copy, (str(site), str(copy / "tests" / "plugins")))
    _ok(_bash("run-scenario pd.toml --quiet", copy, env), "run-scenario pd.toml with the plug-in")
