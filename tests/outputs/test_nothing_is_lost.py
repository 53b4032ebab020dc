"""No command deletes or overwrites a file it did not write (docs/results.md#what-a-command-may-replace).

One table of cases per command, each run through the command's own `main` as a user would
call it: the user's files are compared byte for byte before and after, and a refusal is one
line on stderr with exit status 2 and no traceback.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from controller.analysis import notebooks
from controller.cosim import cli as run_scenario_cli
from controller.cosim import export_cli
from controller.sweep import cli as sweep_cli
from controller.tuning import cli as tune_cli
from controller.viewing import cli as viewing_cli
from fmu_src import build

REPO = Path(__file__).resolve().parents[2]
SHORT = ["--set", "run.duration=0.05", "--quiet"]
USER_FILE = b"the user's own bytes\n"


def tree(folder: Path) -> dict[str, bytes]:
    """Every file under `folder` with its bytes."""
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def users_files(folder: Path, *names: str) -> dict[str, bytes]:
    """Write the user's files `names` into `folder`; return them with their bytes."""
    folder.mkdir(parents=True, exist_ok=True)
    for name in names:
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / name).write_bytes(USER_FILE + name.encode())
    return {name: USER_FILE + name.encode() for name in names}


def still_there(folder: Path, before: dict[str, bytes]) -> None:
    after = tree(folder)
    assert {name: after.get(name) for name in before} == before


def refused(capsys, rc: int, *named: str) -> str:
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert rc == 2, err
    assert len(lines) == 1, err
    assert "Traceback" not in err
    for text in named:
        assert text in lines[0], lines[0]
    return lines[0]


@pytest.fixture
def here(tmp_path, monkeypatch):
    """A working folder of the user's, with results/ under it, as the current directory."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("ARM_RESULTS_DIR", raising=False)
    return tmp_path


@pytest.fixture(scope="module")
def fig19_result(tmp_path_factory, fmu2_path):
    """A real, short result of run-scenario, copied fresh by `result` for each test."""
    out = tmp_path_factory.mktemp("fig19") / "fig19"
    assert run_scenario_cli.main([str(REPO / "scenarios/fig19.toml"), "--out", str(out), "--fmu", str(fmu2_path),
                                  *SHORT]) == 0
    return out


# --- run-scenario --------------------------------------------------------------------------------

def run(out, fmu2_path, *extra) -> int:
    return run_scenario_cli.main([str(REPO / "scenarios/fig19.toml"), "--fmu", str(fmu2_path), *SHORT,
                                  *(["--out", str(out)] if out is not None else []), *extra])


def test_run_scenario_refuses_a_folder_of_the_users(here, fmu2_path, capsys):
    before = users_files(here / "mydata", "thesis.tex", "figures/a.pdf")
    refused(capsys, run(here / "mydata", fmu2_path), "mydata", "thesis.tex")
    still_there(here / "mydata", before)
    assert sorted(p.name for p in here.iterdir()) == ["mydata"]  # no partial folder either


@pytest.mark.parametrize("given", [".", "{here}"])
def test_run_scenario_refuses_the_current_folder_with_the_users_files(given, here, fmu2_path, capsys):
    before = users_files(here, "thesis.tex")
    refused(capsys, run(given.format(here=here), fmu2_path), "thesis.tex")
    still_there(here, before)


def test_run_scenario_refuses_the_results_folder_itself(here, fmu2_path, capsys):
    assert run(None, fmu2_path) == 0  # results/fig19-run.duration=0.05/ and results/index.csv
    capsys.readouterr()
    before = tree(here / "results")
    assert len(before) >= 5
    refused(capsys, run(here / "results", fmu2_path), "results")
    assert tree(here / "results") == before


def test_a_rerun_keeps_plots_notes_and_folders_the_run_does_not_write(here, fmu2_path, capsys):
    out = here / "run"
    assert run(out, fmu2_path) == 0
    assert viewing_cli.plot_main([str(out)]) == 0  # plot.png, by plot-run
    before = users_files(out, "notes.txt", "figures/fig19.svg")
    before["plot.png"] = (out / "plot.png").read_bytes()
    first_csv = (out / "timeseries.csv").read_bytes()
    assert run(out, fmu2_path, "--set", "run.duration=0.1") == 0
    still_there(out, before)
    assert (out / "timeseries.csv").read_bytes() != first_csv  # the run itself was replaced
    assert viewing_cli.plot_main([str(out)]) == 0  # and plot-run may replace its own plot


def test_a_rerun_removes_only_the_earlier_runs_own_files(here, fmu2_path, tmp_path):
    """A fuzzy run with a scheduler file leaves scheduler.toml; a robust run after it does not
    write one: the earlier run's copy goes, the user's files stay."""
    out = here / "run"
    tuned = REPO / "scenarios" / "tuned" / "fig13_fig19.scheduler.toml"
    assert run(out, fmu2_path, "--set", f'controller.scheduler="{tuned}"') == 0
    assert (out / "scheduler.toml").is_file()
    before = users_files(out, "notes.txt")
    assert run(out, fmu2_path, "--set", "controller.law=robust") == 0
    assert not (out / "scheduler.toml").exists()
    still_there(out, before)


def test_run_scenario_refuses_to_write_over_a_users_file_of_a_result_name(here, fmu2_path, capsys):
    before = users_files(here / "run", "timeseries.csv")
    refused(capsys, run(here / "run", fmu2_path), "timeseries.csv")
    still_there(here / "run", before)


def test_a_users_index_csv_in_the_results_folder_is_left_alone(here, fmu2_path, capsys):
    before = users_files(here / "results", "index.csv")
    assert run(None, fmu2_path) == 0
    assert "index.csv: not written by run-scenario" in capsys.readouterr().err
    still_there(here / "results", before)


# --- the commands that write one file: plot-run, compare-runs, export-ssp, run-notebooks -------

def plot(result, target):
    return viewing_cli.plot_main([str(result), "--out", str(target)])


def compare(result, target):
    return viewing_cli.compare_main([str(result), "--csv", str(target)])


def markdown(result, target):
    return viewing_cli.compare_main([str(result), "--markdown", str(target)])


FILE_COMMANDS = {"plot-run": (plot, "fig.png"), "compare-runs --csv": (compare, "table.csv"),
                 "compare-runs --markdown": (markdown, "table.md")}


@pytest.mark.parametrize("command", sorted(FILE_COMMANDS))
def test_file_commands_refuse_a_users_file_and_replace_their_own(command, here, fig19_result, capsys):
    write, name = FILE_COMMANDS[command]
    before = users_files(here / "mine", name, "notes.txt")
    refused(capsys, write(fig19_result, here / "mine" / name), name, "not written by")
    still_there(here / "mine", before)
    assert write(fig19_result, here / "mine" / f"new-{name}") == 0  # beside the user's files
    assert write(fig19_result, here / "mine" / f"new-{name}") == 0  # again: its own file
    still_there(here / "mine", before)


def test_no_command_writes_over_a_file_another_command_wrote(here, fig19_result, capsys):
    assert plot(fig19_result, here / "fig19.png") == 0
    drawn = (here / "fig19.png").read_bytes()
    capsys.readouterr()
    refused(capsys, markdown(fig19_result, here / "fig19.png"), "not written by compare-runs")
    assert (here / "fig19.png").read_bytes() == drawn


def test_export_ssp_refuses_a_users_file_of_its_name(here, capsys):
    before = users_files(here / "ssp", "fig19.ssp", "notes.txt")
    rc = export_cli.main([str(REPO / "scenarios/fig19.toml"), "--out", str(here / "ssp")])
    refused(capsys, rc, "fig19.ssp", "not written by export-ssp")
    still_there(here / "ssp", before)


def test_run_notebooks_refuses_a_users_report_before_running_anything(here, capsys, monkeypatch):
    monkeypatch.setenv("ARM_RESULTS_DIR", str(here / "results"))
    before = users_files(here / "reports", "paper_figures.html")
    rc = notebooks.main(["--only", "paper_figures", "--out", str(here / "reports")])
    refused(capsys, rc, "paper_figures.html", "not written by run-notebooks")
    still_there(here / "reports", before)
    assert not (here / "results").exists()  # refused before any notebook ran


def test_build_fmu_refuses_a_users_file_where_an_fmu_goes(here, capsys):
    before = users_files(here / "b", "fmi2/TwoLinkArm.fmu", "notes.txt")
    refused(capsys, build.main(["--fmi", "2", "--out", str(here / "b")]), "TwoLinkArm.fmu", "not written by build-fmu")
    still_there(here / "b", before)
    assert not (here / "b" / "fmi2" / "ArmController.fmu").exists()  # checked before any was built


# --- the commands that own a folder: run-sweep, tune-fuzzy ------------------------------------

def sweep_file(folder: Path) -> Path:
    path = folder / "tiny.sweep.toml"
    path.write_text(textwrap.dedent(f"""
        description = "two points of Fig. 11, 0.05 s"
        base = "{REPO / 'scenarios' / 'fig11.toml'}"
        [fixed]
        "run.duration" = 0.05
        "run.settling_time" = 0.01
        [grid]
        "controller.alpha" = [50.0, 100.0]
    """))
    return path


def tune_file(folder: Path) -> Path:
    path = folder / "tiny.tune.toml"
    path.write_text(textwrap.dedent(f"""
        description = "Fig. 13 cut to 0.05 s, five evaluations"
        [[scenarios]]
        file = "{REPO / 'scenarios' / 'fig13.toml'}"
        set = {{ "run.duration" = 0.05, "run.settling_time" = 0.01 }}
        [objective]
        metric = "max_abs_e"
        [vary.centres]
        alpha = [0.0, 250.0]
        [optimiser]
        seed = 1
        [budget]
        evaluations = 5
        batch = 4
    """))
    return path


def sweep(spec: Path, out, fmu2_path) -> int:
    return sweep_cli.main([str(spec), "--out", str(out), "--workers", "1", "--fmu", str(fmu2_path), "--no-progress"])


def tune(spec: Path, out, fmu2_path) -> int:
    return tune_cli.main([str(spec), "--out", str(out), "--workers", "1"], fmu_path=fmu2_path)


FOLDER_COMMANDS = {"run-sweep": (sweep_file, sweep), "tune-fuzzy": (tune_file, tune)}


@pytest.mark.parametrize("command", sorted(FOLDER_COMMANDS))
@pytest.mark.parametrize("given", ["mydata", ".", "{here}"])
def test_folder_commands_refuse_a_folder_of_the_users(command, given, here, fmu2_path, capsys):
    make, go = FOLDER_COMMANDS[command]
    spec = make(here)
    before = users_files(here / "mydata", "thesis.tex") if given == "mydata" else {**tree(here), **users_files(here, "thesis.tex")}
    target = here / "mydata" if given == "mydata" else given.format(here=here)
    refused(capsys, go(spec, target, fmu2_path), "thesis.tex")
    still_there(here / "mydata" if given == "mydata" else here, before)


@pytest.mark.parametrize("command", sorted(FOLDER_COMMANDS))
def test_folder_commands_keep_the_users_files_on_a_rerun(command, here, fmu2_path, capsys):
    make, go = FOLDER_COMMANDS[command]
    spec = make(here)
    assert go(spec, here / "out", fmu2_path) == 0
    before = users_files(here / "out", "notes.txt")
    assert go(spec, here / "out", fmu2_path) == 0  # nothing left to run: it finishes at once
    still_there(here / "out", before)
