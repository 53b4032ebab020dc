"""Laws by name and trajectories by kind through the real run-scenario command: a law plug-in
found through the entry-point group twolink.laws (tests/plugins/pd_gravity_law.py, not part of
the package), the quintic trajectory, and --set controller.law=... on another law's scenario."""

from __future__ import annotations

import math
import os
import subprocess
import tomllib
from pathlib import Path

import numpy as np
import pytest

from cosim_helpers import RUN_SCENARIO, SCENARIOS, read_csv, read_summary

PLUGINS = Path(__file__).resolve().parents[1] / "plugins"
# Table II arm (docs/paper.md §1) written again: G(q) = ((p4 + p5) g c1 + p6 g c12, p6 g c12).
P4, P5, P6, G = 5.0, 5.0, 2.5, 9.81

PD_SCENARIO = """
description = "PD plus gravity compensation (a plug-in law, not from the paper)"
[run]
duration = 1.0
period = 1e-3
[controller]
law = "pd_gravity"
Kp = [400.0, 300.0]
Kd = [40.0, 30.0]
"""


def _plugin_env(tmp_path: Path) -> dict:
    """An environment whose Python finds the plug-in as an installed distribution would be:
    a *.dist-info folder with an entry_points.txt, and the module, on PYTHONPATH."""
    site = tmp_path / "site"
    info = site / "twolink_pd_gravity-0.1.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: twolink-pd-gravity\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[twolink.laws]\npd_gravity = pd_gravity_law:PDGravityLaw\n")
    path = [str(site), str(PLUGINS), os.environ.get("PYTHONPATH", "")]
    return {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in path if p), "PYTHONWARNINGS": "ignore"}


def _run(args, env=None):
    return subprocess.run([*RUN_SCENARIO, *map(str, args), "--quiet"], capture_output=True, text=True,
                          timeout=300, env=env or {**os.environ, "PYTHONWARNINGS": "ignore"})


def test_a_plug_in_law_runs_through_run_scenario_and_applies_its_own_formula(tmp_path, fmu2_path):
    path = tmp_path / "pd.toml"
    path.write_text(PD_SCENARIO)
    out = tmp_path / "out"
    proc = _run([path, "--out", out, "--fmu", fmu2_path], env=_plugin_env(tmp_path))
    assert proc.returncode == 0, proc.stderr
    assert read_summary(out)["status"] == "ok" and read_summary(out)["steps"] == 1000
    resolved = tomllib.loads((out / "scenario.toml").read_text())["controller"]
    assert resolved == {"law": "pd_gravity", "Kp": [400.0, 300.0], "Kd": [40.0, 30.0]}
    df = read_csv(out)
    t, q1, q2, dq1, dq2 = (df[c].to_numpy() for c in ("t", "q1", "q2", "dq1", "dq2"))
    qd = -1.5 + 1.5 * np.cos(t)          # the default cosine trajectory, both joints
    dqd = -1.5 * np.sin(t)
    np.testing.assert_allclose(df["qd1"], qd, rtol=0, atol=1e-15)
    g12 = P6 * G * np.cos(q1 + q2)
    tau1 = (P4 + P5) * G * np.cos(q1) + g12 - 400 * (q1 - qd) - 40 * (dq1 - dqd)
    tau2 = g12 - 300 * (q2 - qd) - 30 * (dq2 - dqd)
    np.testing.assert_allclose(df["tau1"], tau1, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(df["tau2"], tau2, rtol=1e-12, atol=1e-9)
    assert df[["alpha", "f_hat1"]].isna().all().all()  # signals a PD law does not have


@pytest.mark.parametrize("change, with_plugin, key, problem", [
    (("Kp = [400.0, 300.0]", "Kp = [400.0, -1.0]"), True, "controller.Kp[1]", "greater than 0"),
    (("Kd = [40.0, 30.0]", "Kd = [40.0, 30.0]\nalpha = 1.0"), True, "controller.alpha",
     "not used by law 'pd_gravity'"),
    (("", ""), False, "controller.law", "unknown law 'pd_gravity': expected 'robust', 'adaptive' or 'fuzzy'"),
])
def test_a_plug_in_law_s_bad_input_is_one_line_naming_the_key(tmp_path, fmu2_path, change, with_plugin,
                                                             key, problem):
    path = tmp_path / "pd.toml"
    path.write_text(PD_SCENARIO.replace(*change))
    proc = _run([path, "--out", tmp_path / "out", "--fmu", fmu2_path],
                env=_plugin_env(tmp_path) if with_plugin else None)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{path}: {key}: "), proc.stderr
    assert problem in lines[0]
    assert not (tmp_path / "out").exists()


QUINTIC_SCENARIO = """
description = "a quintic point-to-point move under the robust law"
[run]
duration = 1.0
period = 1e-3
[trajectory]
kind = "quintic"
end = [-1.0, 0.5]
duration = [0.6, 0.4]
[controller]
law = "robust"
"""


def test_a_quintic_scenario_runs_through_run_scenario(tmp_path, fmu2_path):
    path = tmp_path / "move.toml"
    path.write_text(QUINTIC_SCENARIO)
    out = tmp_path / "out"
    proc = _run([path, "--out", out, "--fmu", fmu2_path])
    assert proc.returncode == 0, proc.stderr
    assert read_summary(out)["status"] == "ok"
    assert tomllib.loads((out / "scenario.toml").read_text())["trajectory"] == {
        "kind": "quintic", "start": [0.0, 0.0], "end": [-1.0, 0.5], "duration": [0.6, 0.4]}
    df = read_csv(out)
    t = df["t"].to_numpy()
    for col, end, T in (("qd1", -1.0, 0.6), ("qd2", 0.5, 0.4)):
        s = np.clip(t / T, 0.0, 1.0)
        np.testing.assert_allclose(df[col], end * (10 * s**3 - 15 * s**4 + 6 * s**5), rtol=0, atol=1e-14)
        assert (df[col][t >= T] == end).all()   # holds the end exactly
    # The arm follows: the robust law tracks the move to well within its size.
    assert max(read_summary(out)["max_abs_e1"], read_summary(out)["max_abs_e2"]) < 0.05


def test_set_controller_law_on_an_adaptive_scenario_drops_the_gains_with_one_note(tmp_path, fmu2_path):
    out = tmp_path / "out"
    fig9 = SCENARIOS / "fig9.toml"
    proc = _run([fig9, "--out", out, "--fmu", fmu2_path, "--set", "controller.law=robust",
                 "--set", "run.duration=0.05"])
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.strip().splitlines() == [
        f"{fig9}: controller.law: law 'robust' does not use controller.eps_d, controller.friction_gain, "
        "controller.alpha, controller.beta, controller.lambda, controller.b1: dropped"]
    resolved = tomllib.loads((out / "scenario.toml").read_text())["controller"]
    assert resolved == {"law": "robust", "Lambda": [30.0, 30.0], "K": [60.0, 60.0], "form": "norm",
                        "eps_p": 0.01}
    df = read_csv(out)
    assert df["alpha"].isna().all() and not math.isnan(df["tau1"].iloc[-1])


def test_set_controller_law_with_a_key_the_new_law_does_not_use_is_refused(tmp_path, fmu2_path):
    fig9 = SCENARIOS / "fig9.toml"
    proc = _run([fig9, "--out", tmp_path / "out", "--fmu", fmu2_path, "--set", "controller.law=robust",
                 "--set", "controller.alpha=5.0"])
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [f"{fig9}: controller.alpha: not used by law 'robust'"]
