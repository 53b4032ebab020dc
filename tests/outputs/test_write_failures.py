"""Every failure to write is one line and exit 2: a read-only file system, a full disk, a file
where a folder should be. The file systems are real: small tmpfs mounts (root only, as in CI),
the full one filled to its last byte before the command runs."""

from __future__ import annotations

import json
import os
import subprocess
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


def _fill(folder: Path) -> None:
    """Write into `folder` until its file system has no byte left."""
    fd = os.open(folder / "filler", os.O_WRONLY | os.O_CREAT)
    try:
        while os.write(fd, b"\0" * 4096):
            pass
    except OSError:
        pass
    finally:
        os.close(fd)


@pytest.fixture
def mounted(tmp_path):
    """mounted(kind) -> a fresh tmpfs folder, "readonly" or "full"."""
    folders = []

    def mount(kind: str) -> Path:
        folder = tmp_path / kind
        folder.mkdir()
        options = "size=64k,ro" if kind == "readonly" else "size=64k"
        done = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(folder)], capture_output=True, text=True)
        if done.returncode != 0:
            pytest.skip(f"no tmpfs can be mounted here ({done.stderr.strip()})")
        folders.append(folder)
        if kind == "full":
            _fill(folder)
        return folder

    yield mount
    for folder in folders:
        subprocess.run(["umount", "-l", str(folder)], check=False)


@pytest.fixture(scope="module")
def result(tmp_path_factory, fmu2_path):
    out = tmp_path_factory.mktemp("fig19") / "fig19"
    assert run_scenario_cli.main([str(REPO / "scenarios/fig19.toml"), "--out", str(out), "--fmu", str(fmu2_path),
                                  *SHORT]) == 0
    return out


@pytest.fixture(scope="module")
def tiny_notebooks(tmp_path_factory):
    folder = tmp_path_factory.mktemp("notebooks")
    notebook = {"cells": [{"cell_type": "code", "execution_count": None, "id": "one", "metadata": {},
                           "outputs": [], "source": ["1 + 1"]}],
                "metadata": {"kernelspec": {"display_name": "Python 3", "language": "python", "name": "python3"}},
                "nbformat": 4, "nbformat_minor": 5}
    (folder / "tiny.ipynb").write_text(json.dumps(notebook))
    return folder


def _tiny_sweep(folder: Path) -> Path:
    path = folder / "tiny.sweep.toml"
    path.write_text(f'base = "{REPO / "scenarios" / "fig11.toml"}"\n[fixed]\n"run.duration" = 0.05\n'
                    '"run.settling_time" = 0.01\n[grid]\n"controller.alpha" = [50.0, 100.0]\n')
    return path


# command -> call(target, fixtures): the exit status, writing into `target`
COMMANDS = {
    "run-scenario": lambda target, f: run_scenario_cli.main(
        [str(REPO / "scenarios/fig19.toml"), "--out", str(target / "run"), "--fmu", str(f["fmu"]), *SHORT]),
    "plot-run": lambda target, f: viewing_cli.plot_main([str(f["result"]), "--out", str(target / "fig.png")]),
    "compare-runs": lambda target, f: viewing_cli.compare_main([str(f["result"]), "--csv", str(target / "t.csv")]),
    "export-ssp": lambda target, f: export_cli.main([str(REPO / "scenarios/fig19.toml"), "--out", str(target)]),
    "run-notebooks": lambda target, f: notebooks.main(["--notebooks", str(f["notebooks"]), "--out", str(target)]),
    "run-sweep": lambda target, f: sweep_cli.main([str(_tiny_sweep(f["tmp"])), "--out", str(target / "sweep"),
                                                   "--workers", "1", "--fmu", str(f["fmu"]), "--no-progress"]),
    "tune-fuzzy": lambda target, f: tune_cli.main([str(REPO / "scenarios/tuned/fig13_fig19.tune.toml"), "--out",
                                                   str(target / "tune"), "--workers", "1"], fmu_path=f["fmu"]),
    "build-fmu": lambda target, f: build.main(["--fmi", "2", "--out", str(target / "build")]),
}


@pytest.fixture
def fixtures(tmp_path, fmu2_path, result, tiny_notebooks, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("ARM_RESULTS_DIR", str(tmp_path / "results"))
    return {"fmu": fmu2_path, "result": result, "notebooks": tiny_notebooks, "tmp": tmp_path}


def _one_line(capsys, rc: int) -> str:
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert rc == 2, err
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


@pytest.mark.parametrize("command", sorted(COMMANDS))
@pytest.mark.parametrize("kind", ["readonly", "full"])
def test_a_file_system_that_takes_nothing_is_one_line_and_exit_2(command, kind, mounted, fixtures, capsys):
    target = mounted(kind)
    before = sorted(os.listdir(target))
    line = _one_line(capsys, COMMANDS[command](target, fixtures))
    assert str(target) in line
    assert ("read-only file system" if kind == "readonly" else "no space left on device") in line.lower()
    assert sorted(os.listdir(target)) == before  # nothing left behind


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_a_file_where_a_folder_should_be_is_one_line_and_exit_2(command, fixtures, tmp_path, capsys):
    (tmp_path / "taken").write_text("a file of the user's")
    line = _one_line(capsys, COMMANDS[command](tmp_path / "taken", fixtures))
    assert f"{tmp_path / 'taken'} is a file, not a folder" in line or "Not a directory" in line
    assert (tmp_path / "taken").read_text() == "a file of the user's"
