"""The closed loop of a scenario as an SSP 1.0 file: both FMUs, every parameter, the wiring.

``export_ssp`` writes ``<stem>.ssp``: ``SystemStructure.ssd`` and the plant and controller FMUs
in ``resources/``. Every parameter the scenario resolves is bound inline on its component, in a
parameter set named after the scenario on both components (so an engine that applies one named
set for the whole system, ecos's ``--parameterSet fig19``, applies them all), the
plant's measured outputs (q1_measured ..., docs/fmu.md#the-measurement) feed the controller's inputs q, dq
and its torques the plant's, the default
experiment runs the scenario's duration with its control period as the fixed step, and the
annotations that libcosim (``osp:FixedStepAlgorithm``) and OMSimulator (``oms:FixedStepMaster``)
need to pick that step are there. Engines that step every FMU before they exchange values (SSP
leaves the order to the engine) apply the torque one period late: docs/ssp.md.
"""

from __future__ import annotations

import zipfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

from fmpy import read_model_description

from controller.written import write_file

NAMESPACES = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    # libcosim matches these prefixes literally, so they are declared once, on the root
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
    "oms": "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd",
}
PLANT, CONTROLLER = "arm", "controller"
# plant output -> controller input, controller output -> plant input: the controller sees what the plant measures
WIRES = [(PLANT, f"{n}_measured", CONTROLLER, n) for n in ("q1", "q2", "dq1", "dq2")] + \
        [(CONTROLLER, n, PLANT, n) for n in ("tau1", "tau2")]


def parameter_set_name(scenario) -> str:
    """The name of the parameter set both components bind: the scenario's (the SSP's stem)."""
    return scenario.name


def _number(x: float) -> str:
    return repr(float(x))


def _connectors(md, component: str) -> list[str]:
    """Every output, and the inputs the loop connects: an unconnected input (the plant's d_ext)
    keeps its start value, and FMPy's SSP runner would feed a listed one another connector's value."""
    wired = {b for a, b, c, d in WIRES if a == component} | {d for a, b, c, d in WIRES if c == component}
    rows = []
    for v in md.modelVariables:
        if v.causality == "output" or (v.causality == "input" and v.name in wired):
            unit = f" unit={quoteattr(v.unit)}" if getattr(v, "unit", None) else ""
            rows.append(f'          <ssd:Connector name={quoteattr(v.name)} kind="{v.causality}">'
                        f"<ssc:Real{unit}/></ssd:Connector>")
    return rows


def _parameters(values: dict) -> list[str]:
    rows = []
    for name, value in values.items():
        if isinstance(value, str):
            typed = f"<ssv:String value={quoteattr(value)}/>"
        elif isinstance(value, int) and not isinstance(value, bool):  # the plant's Integer parameters
            typed = f'<ssv:Integer value="{value}"/>'
        else:
            typed = f'<ssv:Real value="{_number(value)}"/>'
        rows.append(f"                <ssv:Parameter name={quoteattr(name)}>{typed}</ssv:Parameter>")
    return rows


def _component(name: str, fmu_name: str, md, values: dict, set_name: str) -> list[str]:
    return ([f'      <ssd:Component name="{name}" source="resources/{fmu_name}" type="application/x-fmu-sharedlibrary">',
             "        <ssd:Connectors>", *_connectors(md, name), "        </ssd:Connectors>",
             "        <ssd:ParameterBindings>", "          <ssd:ParameterBinding>",
             "            <ssd:ParameterValues>",
             f'              <ssv:ParameterSet version="1.0" name={quoteattr(set_name)}>', "                <ssv:Parameters>"]
            + _parameters(values)
            + ["                </ssv:Parameters>", "              </ssv:ParameterSet>",
               "            </ssd:ParameterValues>", "          </ssd:ParameterBinding>",
               "        </ssd:ParameterBindings>", "      </ssd:Component>"])


def system_structure(scenario, plant_md, controller_md, plant_values: dict, controller_values: dict) -> str:
    """The text of SystemStructure.ssd."""
    run = scenario.run
    xmlns = " ".join(f'xmlns:{k}="{v}"' for k, v in NAMESPACES.items())
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             f'<ssd:SystemStructureDescription version="1.0" name={quoteattr(scenario.name)} {xmlns}>',
             f'  <ssd:System name="closed_loop" description={quoteattr(scenario.description)}>',
             "    <ssd:Elements>"]
    lines += _component(PLANT, "TwoLinkArm.fmu", plant_md, plant_values, parameter_set_name(scenario))
    lines += _component(CONTROLLER, "ArmController.fmu", controller_md, controller_values, parameter_set_name(scenario))
    lines += ["    </ssd:Elements>", "    <ssd:Connections>"]
    lines += [f'      <ssd:Connection startElement="{a}" startConnector="{b}" endElement="{c}" endConnector="{d}"/>'
              for a, b, c, d in WIRES]
    lines += ["    </ssd:Connections>",
              "    <ssd:Annotations>",
              '      <ssc:Annotation type="org.openmodelica">',
              "        <oms:Annotations>",
              "          <oms:SimulationInformation>",
              f'            <oms:FixedStepMaster description="oms-ma" stepSize="{_number(run.period)}"/>',
              "          </oms:SimulationInformation>",
              "        </oms:Annotations>",
              "      </ssc:Annotation>",
              "    </ssd:Annotations>",
              "  </ssd:System>",
              f'  <ssd:DefaultExperiment startTime="0" stopTime="{_number(run.duration)}">',
              "    <ssd:Annotations>",
              '      <ssc:Annotation type="com.opensimulationplatform">',
              f'        <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="{_number(run.period)}"/></osp:Algorithm>',
              "      </ssc:Annotation>",
              "    </ssd:Annotations>",
              "  </ssd:DefaultExperiment>",
              "</ssd:SystemStructureDescription>", ""]
    return "\n".join(lines)


def export_ssp(scenario, out_dir: Path | str, plant_fmu: Path, controller_fmu: Path) -> Path:
    """Write ``out_dir/<scenario stem>.ssp`` (aside, then renamed in, and only over an SSP that
    export-ssp wrote: controller.written); return its path."""
    from controller.controller_fmu import parameter_values

    plant_md = read_model_description(str(plant_fmu))
    controller_md = read_model_description(str(controller_fmu))
    for md, fmu in ((plant_md, plant_fmu), (controller_md, controller_fmu)):
        if md.fmiVersion != plant_md.fmiVersion:
            raise ValueError(f"{fmu} is FMI {md.fmiVersion}, {plant_fmu} is FMI {plant_md.fmiVersion}")
    ssd = system_structure(scenario, plant_md, controller_md, scenario.plant.resolved(),
                           parameter_values(scenario))
    def write(aside: Path) -> None:
        with zipfile.ZipFile(aside, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.writestr("SystemStructure.ssd", ssd)
            zf.write(plant_fmu, "resources/TwoLinkArm.fmu")
            zf.write(controller_fmu, "resources/ArmController.fmu")

    return write_file(Path(out_dir) / f"{scenario.name}.ssp", write, "export-ssp", "--out")




def fmpy_parameter_set(ssp_path: Path | str):
    """The parameters an SSP binds, as the ``parameter_set`` of FMPy's SSP runner
    (``fmpy.ssp.simulation.simulate_ssp``), which applies no binding of the SSD itself: each
    component's values (read by FMPy's own ``read_ssd``, inline or from a ``source`` file) under
    ``<component>.<name>``. The runner cannot set strings: they are left out, and a string that
    differs from its FMU's start value (which the FMU then keeps) is a ValueError naming it."""
    import io
    from types import SimpleNamespace

    from fmpy.ssp.ssd import read_ssd

    parameters = []
    with zipfile.ZipFile(ssp_path) as zf:
        for component in read_ssd(str(ssp_path)).system.elements:
            starts = {v.name: v.start for v in
                      read_model_description(io.BytesIO(zf.read(component.source))).modelVariables}
            for binding in component.parameterBindings:
                for values in binding.parameterValues:
                    for p in values.parameters:
                        if p.type != "String":
                            parameters.append(SimpleNamespace(name=f"{component.name}.{p.name}", value=p.value))
                        elif p.value != starts.get(p.name):
                            raise ValueError(f"{ssp_path}: {component.name}.{p.name} = {p.value!r}: FMPy's SSP runner "
                                             f"cannot set strings, and the FMU's own is {starts.get(p.name)!r}")
    return SimpleNamespace(parameters=parameters)
