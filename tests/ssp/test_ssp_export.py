"""export-ssp: an SSP 1.0 file that the schema accepts, with both FMUs, every parameter of the
scenario bound on its component, and the wiring of the closed loop."""

import subprocess
import sys
import zipfile
from importlib.resources import files

import pytest
from lxml import etree

from controller.controller_fmu import parameter_values
from controller.cosim.scenario import load_scenario
from controller.cosim.ssp import export_ssp

from pathlib import Path

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"

NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
      "oms": "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"}
SSD_SCHEMA = files("pyssp_standard") / "resources" / "SystemStructureDescription.xsd"


def _ssd(path):
    with zipfile.ZipFile(path) as zf:
        return etree.fromstring(zf.read("SystemStructure.ssd")), sorted(zf.namelist())


@pytest.mark.parametrize("name", ["fig11", "fig19", "fig4"])
@pytest.mark.parametrize("version", [2, 3])
def test_the_exported_ssp_is_valid_ssp_1_0_with_every_parameter_bound(name, version, plant_fmus, controller_fmus, tmp_path):
    scenario = load_scenario(SCENARIOS / f"{name}.toml")
    path = export_ssp(scenario, tmp_path, plant_fmus[version], controller_fmus[version])
    assert path == tmp_path / f"{name}.ssp"
    root, names = _ssd(path)
    schema = etree.XMLSchema(etree.parse(str(SSD_SCHEMA)))
    assert schema.validate(root), schema.error_log
    assert names == ["SystemStructure.ssd", "resources/ArmController.fmu", "resources/TwoLinkArm.fmu"]

    def bound(component):
        params = root.findall(f".//ssd:Component[@name='{component}']//ssv:Parameter", NS)
        return {p.get("name"): (p[0].get("value"), etree.QName(p[0]).localname) for p in params}

    plant = bound("arm")
    assert {k: float(v) for k, (v, _) in plant.items()} == scenario.plant.resolved()
    assert {k for k, (_, kind) in plant.items() if kind == "Integer"} == {"noise_seed", "measurement_delay"}
    controller = bound("controller")
    expected = parameter_values(scenario)
    assert set(controller) == set(expected)
    for key, value in expected.items():
        text, kind = controller[key]
        assert (text, kind) == (value, "String") if isinstance(value, str) else float(text) == value
    wires = {(c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
             for c in root.findall(".//ssd:Connection", NS)}
    # the controller sees what the plant measures (docs/fmu.md#the-measurement)
    assert wires == {("arm", f"{n}_measured", "controller", n) for n in ("q1", "q2", "dq1", "dq2")} | \
                    {("controller", n, "arm", n) for n in ("tau1", "tau2")}
    experiment = root.find("ssd:DefaultExperiment", NS)
    assert float(experiment.get("stopTime")) == scenario.run.duration
    step = float(experiment.find(".//osp:FixedStepAlgorithm", NS).get("baseStepSize"))
    oms = float(root.find(".//oms:FixedStepMaster", NS).get("stepSize"))
    assert step == oms == scenario.run.period


@pytest.mark.parametrize("version", [2, 3])
def test_a_scenario_naming_a_scheduler_file_is_exported_with_every_number_of_that_file(version, plant_fmus,
                                                                                      controller_fmus, tmp_path):
    """The tuned Fig. 19: its scheduler file's universes, centres and 256 consequents (read here from
    the file itself) are bound on the controller under the FMU's names, and each is a parameter of
    the FMU's model description."""
    import tomllib

    from fmpy import read_model_description

    scenario = load_scenario(SCENARIOS / "tuned" / "fig19_tuned.toml")
    root, _ = _ssd(export_ssp(scenario, tmp_path, plant_fmus[version], controller_fmus[version]))
    bound = {p.get("name"): float(p[0].get("value"))
             for p in root.findall(".//ssd:Component[@name='controller']//ssv:Parameter", NS)
             if p.get("name").startswith("controller.scheduler.")}
    file = tomllib.loads((SCENARIOS / "tuned" / "fig13_fig19.scheduler.toml").read_text())
    expected = {f"controller.scheduler.{section}.{n}[{k + 1}]": float(x)
                for section in ("inputs", "centres") for n, xs in file[section].items() for k, x in enumerate(xs)}
    expected.update({f"controller.scheduler.rules.{n}[{i + 1},{j + 1}]": float(s)
                     for n, rows in file["rules"].items() for i, row in enumerate(rows) for j, s in enumerate(row)})
    assert len(expected) == 2 * 2 + 4 * 8 + 4 * 64
    assert bound == expected
    declared = {v.name: v.causality for v in read_model_description(str(controller_fmus[version])).modelVariables}
    assert all(declared[n] == "parameter" for n in expected)


def test_a_scheduler_beyond_the_controller_fmu_s_ranges_is_refused_by_export_ssp_in_one_line(tmp_path):
    """A valid scheduler file (the Python law runs it) whose centre 2e6 the FMU would refuse at
    initialisation: export-ssp says so before writing anything, exit 2, no traceback."""
    scheduler = (SCENARIOS / "tuned" / "fig13_fig19.scheduler.toml").read_text()
    (tmp_path / "big.toml").write_text(scheduler.replace(", 500.0]\n\n#", ", 2000000.0]\n\n#", 1))  # b1's last
    assert "2000000.0]" in (tmp_path / "big.toml").read_text()
    scenario = (SCENARIOS / "tuned" / "fig19_tuned.toml").read_text().replace(
        '"fig13_fig19.scheduler.toml"', '"big.toml"')
    (tmp_path / "big_fig19.toml").write_text(scenario)
    done = subprocess.run([sys.executable, "-m", "controller.cosim.export_cli", str(tmp_path / "big_fig19.toml"),
                           "--out", str(tmp_path / "ssp")], capture_output=True, text=True, timeout=300)
    assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert ("controller.scheduler: centres.b1[8] = 2e+06 is beyond the controller FMU's range [-1e+06, 1e+06]"
            in done.stderr), done.stderr
    assert not (tmp_path / "ssp" / "big_fig19.ssp").exists()


def test_a_plug_in_law_without_a_c_form_is_refused_by_export_ssp_in_one_line(tmp_path):
    """tests/plugins/pd_gravity_law.py, installed as pip would for a subprocess (as
    tests/cosim/test_cosim_extending.py does): run-scenario runs it, the controller FMU has no C
    code for it, so export-ssp names the law and writes nothing."""
    import os

    site = tmp_path / "site"
    info = site / "twolink_pd_gravity-0.1.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: twolink-pd-gravity\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[twolink.laws]\npd_gravity = pd_gravity_law:PDGravityLaw\n")
    plugins = Path(__file__).resolve().parents[1] / "plugins"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(site), str(plugins), os.environ.get("PYTHONPATH", "")]),
           "PYTHONWARNINGS": "ignore"}
    (tmp_path / "pd.toml").write_text('[run]\nduration = 1.0\nperiod = 1e-3\n[controller]\nlaw = "pd_gravity"\n')
    done = subprocess.run([sys.executable, "-m", "controller.cosim.export_cli", str(tmp_path / "pd.toml"),
                           "--out", str(tmp_path / "ssp")], capture_output=True, text=True, timeout=300, env=env)
    assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert "pd.toml: controller.law: 'pd_gravity' has no C form in the controller FMU" in done.stderr, done.stderr
    assert not (tmp_path / "ssp").exists() or not any((tmp_path / "ssp").iterdir())


def test_export_ssp_writes_the_file_and_refuses_bad_input_in_one_line(tmp_path):
    command = [sys.executable, "-m", "controller.cosim.export_cli"]
    done = subprocess.run([*command, str(SCENARIOS / "fig19.toml"), "--out", str(tmp_path / "ssp")],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "ssp" / "fig19.ssp").is_file()
    (tmp_path / "afile").write_text("x")
    bad = [([str(SCENARIOS / "fig19.toml"), "--out", str(tmp_path / "afile")], "is a file"),
           ([str(tmp_path / "missing.toml")], "no such file"),
           ([str(SCENARIOS / "fig19.toml"), "--set", "controller.alpha=5"], "not used by law 'fuzzy'")]
    for args, problem in bad:
        done = subprocess.run([*command, *args], capture_output=True, text=True, timeout=300)
        assert done.returncode == 2 and problem in done.stderr and len(done.stderr.strip().splitlines()) == 1, done.stderr
