"""Where run-scenario writes (docs/results.md), checked by real runs of the console script in a
folder of their own: a run with overrides, another FMI version or another FMU never replaces
the result of the scenario file as it is; a diverged run that replaces an ok result says so;
results/index.csv lists every result; the notebooks' runs land in the same folders; a run
leaves nothing in the temporary folder."""

from __future__ import annotations

import csv
import os
import shutil
import subprocess
import tomllib
from pathlib import Path

import pytest

from controller.cosim.results import read_overrides
from cosim_helpers import RUN_SCENARIO, read_summary, write_scenario_copy

SHORT = {"run.duration": 0.05, "run.period": 1e-3}


@pytest.fixture
def project(tmp_path, fmu2_path, fmu3_path):
    """A user's folder: scenarios/fig5.toml (a short Fig. 5) and the FMUs already built in
    build/, as run-scenario builds them on its first run."""
    write_scenario_copy(tmp_path / "scenarios", "fig5", SHORT)
    (tmp_path / "pyproject.toml").write_text("")  # the notebooks' helpers find their project by it
    for version, fmu in ((2, fmu2_path), (3, fmu3_path)):
        (tmp_path / "build" / f"fmi{version}").mkdir(parents=True)
        shutil.copy(fmu, tmp_path / "build" / f"fmi{version}" / "TwoLinkArm.fmu")  # newer than fmu_src/
    return tmp_path


def run_in(folder: Path, *args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    environment = {k: v for k, v in os.environ.items() if k != "ARM_RESULTS_DIR"}
    return subprocess.run([*RUN_SCENARIO, *args, "--quiet"], cwd=folder, capture_output=True, text=True,
                          timeout=300, env={**environment, **(env or {})})


def folder_bytes(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def index(results: Path) -> dict[str, dict]:
    with open(results / "index.csv", newline="") as f:
        return {row["folder"]: row for row in csv.DictReader(f)}


def test_overrides_fmi_and_fmu_go_to_folders_of_their_own_and_the_files_result_stays(project, fmu2_path):
    assert run_in(project, "scenarios/fig5.toml").returncode == 0
    canonical = project / "results" / "fig5"
    before = folder_bytes(canonical)
    assert run_in(project, "scenarios/fig5.toml", "--fmi", "3").returncode == 0
    assert run_in(project, "scenarios/fig5.toml", "--set", "run.duration=0.02", "--set", "run.log_every=2").returncode == 0
    assert run_in(project, "scenarios/fig5.toml", "--fmu", str(fmu2_path)).returncode == 0
    assert folder_bytes(canonical) == before  # the result of the file as it is, byte for byte

    assert read_summary(project / "results" / "fig5-run.fmi=3")["fmi"] == 3
    changed = project / "results" / "fig5-run.duration=0.02,run.log_every=2"
    assert read_summary(changed)["steps"] == 20 and read_summary(changed)["logged_rows"] == 10
    # scenario.toml is the scenario that ran, and names its overrides in its first lines
    ran = tomllib.loads((changed / "scenario.toml").read_text())
    assert ran["run"]["duration"] == 0.02 and ran["run"]["log_every"] == 2
    assert read_overrides(changed / "scenario.toml") == {"run.duration": 0.02, "run.log_every": 2}
    own_fmu = read_summary(project / "results" / f"fig5-fmu={read_summary(canonical)['fmu_sha256'][:8]}")
    assert own_fmu["fmu_path"] == str(fmu2_path.resolve())

    rows = index(project / "results")
    assert sorted(rows) == sorted(p.name for p in (project / "results").iterdir() if p.is_dir())
    assert rows["fig5"]["overrides"] == "" and rows["fig5"]["status"] == "ok"
    assert rows["fig5-run.fmi=3"]["overrides"] == "run.fmi=3" and rows["fig5-run.fmi=3"]["fmi"] == "3"
    assert rows[changed.name]["overrides"] == "run.duration=0.02 run.log_every=2"
    assert float(rows["fig5"]["max_abs_e1"]) == read_summary(canonical)["max_abs_e1"]
    assert all(row["scenario"] == "fig5" and row["date"] for row in rows.values())


def test_long_or_structured_overrides_get_a_hash_and_the_index_says_what_they_are(project):
    proc = run_in(project, "scenarios/fig5.toml", "--set", "controller.K=[70.0, 70.0]")
    assert proc.returncode == 0, proc.stderr
    (folder,) = [p for p in (project / "results").iterdir() if p.is_dir()]
    assert folder.name.startswith("fig5-") and len(folder.name) == len("fig5-") + 8
    assert index(project / "results")[folder.name]["overrides"] == "controller.K=[70.0, 70.0]"


def test_a_diverged_run_that_replaces_an_ok_result_says_so(project):
    assert run_in(project, "scenarios/fig5.toml").returncode == 0
    write_scenario_copy(project / "scenarios", "fig5", {**SHORT, "run.error_bound": 1e-9})  # the file edited
    proc = run_in(project, "scenarios/fig5.toml")
    assert proc.returncode == 1
    assert "replaced the complete ok result in results/fig5" in proc.stderr
    assert read_summary(project / "results" / "fig5")["status"] == "diverged"
    assert index(project / "results")["fig5"]["status"] == "diverged"


def test_a_run_of_an_edited_scenario_file_says_it_replaced_the_earlier_result(project):
    assert run_in(project, "scenarios/fig5.toml").returncode == 0
    write_scenario_copy(project / "scenarios", "fig5", {**SHORT, "run.duration": 0.03})
    proc = run_in(project, "scenarios/fig5.toml")
    assert proc.returncode == 0
    assert "replaced the result in results/fig5, a run of another version of scenarios/fig5.toml" in proc.stderr
    assert run_in(project, "scenarios/fig5.toml").stderr == ""  # the same scenario again: nothing to say


def test_out_writes_exactly_there_and_no_index(project):
    proc = run_in(project, "scenarios/fig5.toml", "--set", "run.duration=0.02", "--out", "elsewhere/mine")
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in (project / "elsewhere").iterdir()) == ["mine"]
    assert read_summary(project / "elsewhere" / "mine")["steps"] == 20
    assert not (project / "results").exists()


def test_run_scenario_and_the_notebooks_use_the_same_folder(project, monkeypatch):
    from controller.analysis import runs

    assert run_in(project, "scenarios/fig5.toml", "--set", "run.duration=0.02").returncode == 0
    monkeypatch.chdir(project)
    monkeypatch.setenv("ARM_RESULTS_DIR", str(project / "results"))
    monkeypatch.delenv("ARM_FMU_PATH", raising=False)  # the FMU in build/, as for run-scenario
    again = runs.run(project / "scenarios" / "fig5.toml", {"run.duration": 0.02})
    assert again.reused and again.folder == project / "results" / "fig5-run.duration=0.02"
    fresh = runs.run(project / "scenarios" / "fig5.toml", {"run.duration": 0.03})
    assert not fresh.reused and fresh.folder.name == "fig5-run.duration=0.03"
    assert "fig5-run.duration=0.03" in index(project / "results")  # the notebooks' runs are indexed too


def test_a_run_leaves_nothing_in_the_temporary_folder_and_removes_what_a_killed_one_left(project):
    private = project / "tmp"
    private.mkdir()
    env = {"TMPDIR": str(private)}
    ended = subprocess.Popen(["true"])
    ended.wait()  # its pid names no process now
    (private / f"twolinkarm-plant-{ended.pid}-abc123" / "binaries").mkdir(parents=True)  # as a SIGKILL leaves it
    assert run_in(project, "scenarios/fig5.toml", env=env).returncode == 0
    assert run_in(project, "scenarios/fig5.toml", "--fmi", "3", env=env).returncode == 0
    assert run_in(project, "scenarios/fig5.toml", "--set", "run.error_bound=1e-9", env=env).returncode == 1
    assert run_in(project, "scenarios/fig5.toml", "--set", "plant.m1=-1.0", env=env).returncode == 2
    assert list(private.iterdir()) == []


def test_version_and_help_list_the_exit_codes_and_the_repeatable_set():
    version = subprocess.run([*RUN_SCENARIO, "--version"], capture_output=True, text=True, timeout=120)
    assert version.returncode == 0 and version.stdout.startswith("run-scenario ")
    helped = subprocess.run([*RUN_SCENARIO, "--help"], capture_output=True, text=True, timeout=120)
    text = " ".join(helped.stdout.split())
    assert helped.returncode == 0 and "exit status:" in text
    for code in ("0 ok", "1 the run diverged", "2 bad input", "3 internal error", "130 interrupted"):
        assert code in text, code
    assert "may be repeated" in text
