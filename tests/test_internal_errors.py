"""A bug inside a command is exit 3 with its traceback and a line that says it is a bug (never
exit 1, which means a diverged run or a failed notebook, nor 2, bad input). Each case breaks one
function deep in the command and runs the command's own `main`."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _break(monkeypatch, target: str) -> None:
    module, name = target.rsplit(".", 1)

    def broken(*args, **kwargs):
        raise RuntimeError("deliberately broken by the test")

    monkeypatch.setattr(f"{module}.{name}", broken)


# command -> (function broken, argv given its main, main)
CASES = {
    "run-scenario": ("controller.cosim.master._summary_head", ["{scenarios}/fig19.toml", "--out", "{tmp}/out",
                                                               "--fmu", "{fmu}", "--quiet"]),
    "plot-run": ("controller.viewing.plot.plot_runs", ["{result}", "--out", "{tmp}/p.png"]),
    "compare-runs": ("controller.viewing.compare.compare_runs", ["{result}"]),
    "export-ssp": ("controller.cosim.ssp.export_ssp", ["{scenarios}/fig19.toml", "--out", "{tmp}/ssp"]),
    "run-notebooks": ("controller.analysis.notebooks.execute_notebook", ["--only", "paper_figures", "--out",
                                                                       "{tmp}/reports"]),
    "build-fmu": ("fmu_src.build.build_fmus", ["--fmi", "2", "--out", "{tmp}/build"]),
}


def _main(command: str):
    from controller.analysis import notebooks
    from controller.cosim import cli, export_cli
    from controller.viewing import cli as viewing
    from fmu_src import build

    return {"run-scenario": cli.main, "plot-run": viewing.plot_main, "compare-runs": viewing.compare_main,
            "export-ssp": export_cli.main, "run-notebooks": notebooks.main, "build-fmu": build.main}[command]


@pytest.fixture(scope="module")
def result(tmp_path_factory, fmu2_path):
    from controller.cosim import run_scenario
    from controller.cosim.scenario import load_scenario, override

    out = tmp_path_factory.mktemp("result") / "fig19"
    scenario = override(load_scenario(REPO / "scenarios" / "fig19.toml"), {"run.duration": 0.05})
    assert run_scenario(scenario, out, fmu_path=fmu2_path)["status"] == "ok"
    return out


@pytest.mark.parametrize("command", sorted(CASES))
def test_a_bug_is_exit_3_with_its_traceback_and_a_line_that_says_so(command, result, fmu2_path, tmp_path,
                                                                    monkeypatch, capsys):
    monkeypatch.setenv("ARM_RESULTS_DIR", str(tmp_path / "results"))
    target, argv = CASES[command]
    _break(monkeypatch, target)
    argv = [a.format(scenarios=REPO / "scenarios", tmp=tmp_path, fmu=fmu2_path, result=result) for a in argv]
    assert _main(command)(argv) == 3
    err = capsys.readouterr().err
    assert "Traceback" in err and "deliberately broken by the test" in err
    last = err.strip().splitlines()[-1]
    assert "internal error" in last and "a bug" in last and "report it" in last, last
    assert "diverged" not in err
