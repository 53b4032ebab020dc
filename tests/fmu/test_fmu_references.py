"""The FMI-LS-REF references inside both plant FMUs (docs/fmu.md#references): a manifest valid against the
layered standard's rules, parameter sets valid SSV, and every reference replayed through FMPy from the
files alone, its outputs inside a band around the reference.

The band: a replay holds the same torques over the same steps as the run, so the plant's numbers differ
only by FMPy's step sizes, which it computes as differences of grid times: off from the period by at most
one ulp of t (2.8e-17 s for t <= 0.2 s). Over N = 2000 steps that moves a state x by at most
N ulp max|dx/dt| (dq: 2000 * 2.8e-17 * max|ddq| ~ 3e-11 for the |ddq| < 500 rad/s2 of these runs),
so a half-width of 1e-8 in each signal's unit holds a right replay hundreds of times over, and a replay
that feeds the inputs wrong (interpolated instead of held) falls outside it."""

import os
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from importlib.resources import files
from pathlib import Path

import numpy as np
import pytest
import xmlschema
from fmpy import simulate_fmu
from fmpy.util import read_csv, read_ref_opt_file, validate_result, validate_signal

from controller.cosim import aot
from fmu_src import references as refs

BAND = 1e-8
FOLDER = refs.FOLDER
SSV = "{http://ssp-standard.org/SSP1/SystemStructureParameterValues}"

# FMI-LS-REF 1.0.0-alpha.1 (its sections "Layered Standard Manifest File" and "Related Files") as a schema:
# the root's fmi-ls attributes from the FMI 3 manifest schema FMPy ships, Related with a required source and
# a role of the standard's table, optional Labels with a name.
LS_REF_SCHEMA = """<?xml version="1.0" encoding="UTF-8"?>
<xs:schema xmlns:xs="http://www.w3.org/2001/XMLSchema" xmlns:fmi-ls="http://fmi-standard.org/fmi-ls-manifest">
  <xs:import namespace="http://fmi-standard.org/fmi-ls-manifest" schemaLocation="{manifest}"/>
  <xs:element name="fmiReferences">
    <xs:complexType>
      <xs:sequence><xs:element name="Related" type="Related" minOccurs="0" maxOccurs="unbounded"/></xs:sequence>
      <xs:attribute ref="fmi-ls:fmi-ls-name" use="required" fixed="org.fmi-standard.fmi-ls-ref"/>
      <xs:attribute ref="fmi-ls:fmi-ls-version" use="required"/>
      <xs:attribute ref="fmi-ls:fmi-ls-description" use="required"
                    fixed="Layered Standard providing information on related files included in an FMU."/>
    </xs:complexType>
  </xs:element>
  <xs:complexType name="Related">
    <xs:sequence>
      <xs:element name="Label" minOccurs="0" maxOccurs="unbounded">
        <xs:complexType>
          <xs:attribute name="name" type="xs:string" use="required" form="unqualified"/>
          <xs:attribute name="description" type="xs:string" form="unqualified"/>
        </xs:complexType>
      </xs:element>
    </xs:sequence>
    <xs:attribute name="type" type="xs:string" form="unqualified"/>
    <xs:attribute name="source" type="xs:anyURI" use="required" form="unqualified"/>
    <xs:attribute name="role" use="required" form="unqualified">
      <xs:simpleType><xs:restriction base="xs:string">
        <xs:pattern value="(document|requirement|specification|model|parameter|system|testcase|experiment(/(smoke-test|validation|uncertainty-analysis))?|result|method|rationale|report|request|delivery|configuration|signature|serialized-state(/.*)?|meta-data|other)"/>
      </xs:restriction></xs:simpleType>
    </xs:attribute>
    <xs:attribute name="description" type="xs:string" form="unqualified"/>
  </xs:complexType>
</xs:schema>
"""


@pytest.fixture(scope="module")
def unpacked(plant_fmus, tmp_path_factory):
    """{version: the folder the FMU's references were unpacked to}."""
    out = {}
    for version, fmu in plant_fmus.items():
        folder = tmp_path_factory.mktemp(f"refs{version}")
        with zipfile.ZipFile(fmu) as zf:
            zf.extractall(folder, [n for n in zf.namelist() if n.startswith(FOLDER + "/")])
        out[version] = folder / FOLDER
    return out


def _related(folder: Path) -> list[dict]:
    return [e.attrib | {"labels": [x.get("name") for x in e]}
            for e in ET.parse(folder / refs.MANIFEST).getroot().findall("Related")]


def _experiment(folder: Path, run: str) -> dict:
    """The files of one run as an importer reads them, through the manifest."""
    entries = [e for e in _related(folder) if f"run:{run}" in e["labels"]]
    by = {(e["role"], e["type"]): folder / e["source"] for e in entries}
    opt = next(p for (role, kind), p in by.items() if role == "experiment" and kind == "text/plain")
    inputs = next(p for (role, kind), p in by.items() if role == "experiment" and kind == "text/csv")
    ssv = ET.parse(by[("parameter", "application/x-ssp-parameter-set")])
    return {"options": read_ref_opt_file(opt), "input": read_csv(inputs), "reference": read_csv(by[("result", "text/csv")]),
            "parameters": {p.get("name"): float(p.find(f"{SSV}Real").get("value")) for p in ssv.iter(f"{SSV}Parameter")}}


def replay(fmu: Path, experiment: dict, input_signals=None) -> np.ndarray:
    o = experiment["options"]
    return simulate_fmu(str(fmu), start_time=o["StartTime"], stop_time=o["StopTime"], output_interval=o["StepSize"],
                        relative_tolerance=o["RelTol"], start_values=experiment["parameters"],
                        input=experiment["input"] if input_signals is None else input_signals,
                        output=list(experiment["reference"].dtype.names[1:]))


def outliers(result: np.ndarray, reference: np.ndarray) -> dict[str, int]:
    """FMPy's band check, the band BAND wide in each signal's unit and one sample long, of the result's
    samples at the reference's times: {signal: samples outside}."""
    t_ref = reference["time"]
    at = np.searchsorted(result["time"], t_ref - 1e-9)
    assert np.allclose(result["time"][at], t_ref, rtol=0, atol=1e-9), "the replay missed reference times"
    counts = {}
    for name in reference.dtype.names[1:]:
        y_ref = reference[name]
        span = np.ptp(y_ref)
        dy = BAND / span if span > 0 else (BAND / abs(y_ref[0]) if y_ref[0] != 0 else 0.1)
        _, _, _, out = validate_signal(t=t_ref.copy(), y=result[name][at], t_ref=t_ref.copy(), y_ref=y_ref,
                                       num=len(t_ref), dx=1, dy=dy)
        counts[name] = int(np.sum(out))
    return counts


@pytest.fixture(scope="module")
def replays(plant_fmus, unpacked):
    """{(version, run): (experiment, FMPy's result)} of every reference in both FMUs."""
    return {(v, run): (e, replay(plant_fmus[v], e)) for v in plant_fmus for run in refs.RUNS
            for e in [_experiment(unpacked[v], run)]}


@pytest.mark.parametrize("version", [2, 3])
def test_the_manifest_follows_the_layered_standard_and_lists_every_file(unpacked, version, tmp_path):
    manifest_xsd = Path(files("fmpy") / "schema" / "fmi3" / "fmi3LayeredStandardManifest.xsd")
    schema_file = tmp_path / "fmi-ls-ref.xsd"
    schema_file.write_text(LS_REF_SCHEMA.format(manifest=manifest_xsd.as_uri()))
    folder = unpacked[version]
    xmlschema.XMLSchema(str(schema_file)).validate(str(folder / refs.MANIFEST))
    listed = {e["source"] for e in _related(folder)}
    assert listed == {p.name for p in folder.iterdir()} - {refs.MANIFEST}
    assert {e["role"] for e in _related(folder)} == {"experiment", "parameter", "result"}
    for run in refs.RUNS:
        assert sorted(e["role"] for e in _related(folder) if f"run:{run}" in e["labels"]) == \
            ["experiment", "experiment", "parameter", "result"]


def test_both_fmus_carry_the_same_references_and_the_parameter_sets_are_valid_ssv(unpacked):
    names = sorted(p.name for p in unpacked[2].iterdir())
    assert names == sorted(p.name for p in unpacked[3].iterdir())
    assert all((unpacked[2] / n).read_bytes() == (unpacked[3] / n).read_bytes() for n in names)
    ssv_schema = xmlschema.XMLSchema(str(files("pyssp_standard") / "resources" / "SystemStructureParameterValues.xsd"))
    for run in refs.RUNS:
        ssv_schema.validate(str(unpacked[2] / f"{run}.ssv"))


def test_the_references_are_the_paper_runs_made_again_byte_for_byte(plant_fmus, unpacked):
    """Not a stale cache: the runs made now with the built FMU give the very bytes the FMU carries."""
    made = refs.generate(plant_fmus[2], refs.scenarios_dir())
    assert made == {n: (unpacked[2] / n).read_bytes() for n in made}


def test_a_first_build_of_fmi_3_alone_makes_the_same_references(unpacked, tmp_path):
    """A new user's first build may be FMI 3's alone (`run-scenario --fmi 3`), with no references in the
    cache yet: they are made with the FMI 3 FMU, whatever the scenarios' run.fmi, and are the same bytes.
    In a process of its own, as a user's build runs; the compiled loops stay in this run's cache."""
    env = dict(os.environ, XDG_CACHE_HOME=str(tmp_path / "cache"), TWOLINK_COMPILED_DIR=str(aot.cache_dir()))
    build = subprocess.run([sys.executable, "-m", "fmu_src.build", "--fmi", "3", "--out", str(tmp_path / "build")],
                           env=env, capture_output=True, text=True, timeout=600)
    assert build.returncode == 0, build.stderr
    assert list((tmp_path / "cache").rglob(refs.MANIFEST)), "the references were not made afresh"
    with zipfile.ZipFile(tmp_path / "build" / "fmi3" / "TwoLinkArm.fmu") as zf:
        made = {n.removeprefix(FOLDER + "/"): zf.read(n) for n in zf.namelist() if n.startswith(FOLDER + "/")}
    assert made == {p.name: p.read_bytes() for p in unpacked[2].iterdir()}


def test_the_experiments_are_short_runs_of_the_scenarios_with_their_disturbance(replays):
    for run in refs.RUNS:
        experiment, _ = replays[(2, run)]
        o, inputs, reference = experiment["options"], experiment["input"], experiment["reference"]
        assert (o["StartTime"], o["StopTime"], o["StepSize"]) == (0, refs.DURATION, 1e-4)
        t = inputs["time"]
        assert len(t) == 2 * round(refs.DURATION / 1e-4)  # a held value: two rows per period but the ends
        assert np.all(t[1:-1:2] == t[2::2]) and np.all(np.diff(t[::2]) > 0)
        assert np.all(inputs["d_ext1"] == 0) and np.all(inputs["d_ext2"] == 0)
        assert reference["time"][-1] == refs.DURATION and len(reference) == round(refs.DURATION / 1e-3) + 1
    # fig11's disturbance (docs/fmu.md), written again: 10 + 10 sin(10 t) + 10 sin(15 t) at each joint
    reference = replays[(2, "fig11")][0]["reference"]
    t = reference["time"]
    assert np.allclose(reference["tau_d1"], 10 + 10 * np.sin(10 * t) + 10 * np.sin(15 * t), rtol=0, atol=1e-12)
    assert np.all(replays[(2, "fig4")][0]["reference"]["tau_d1"] == 0)


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("run", refs.RUNS)
def test_every_reference_replays_inside_the_band(replays, version, run):
    experiment, result = replays[(version, run)]
    assert outliers(result, experiment["reference"]) == dict.fromkeys(refs.OUTPUTS, 0)
    # the FMI cross-check's own rule (FMPy's default band, 10 % of each signal's range): nothing outside
    assert validate_result(result, experiment["reference"], stop_time=refs.DURATION) == 0


def test_the_band_check_fails_a_perturbed_reference(replays):
    experiment, result = replays[(2, "fig19")]
    perturbed = experiment["reference"].copy()
    perturbed["q2"][len(perturbed) // 2] += 10 * BAND
    assert outliers(result, perturbed) == dict.fromkeys(refs.OUTPUTS, 0) | {"q2": 1}


def test_the_band_check_fails_a_replay_that_interpolates_the_torques(plant_fmus, replays):
    """The input file's repeated time stamps matter: one row per period, read with FMPy's linear
    interpolation, moves the outputs out of the band."""
    experiment, _ = replays[(2, "fig11")]
    one_row_per_period = experiment["input"][np.concatenate(([True], np.diff(experiment["input"]["time"]) > 0))]
    result = replay(plant_fmus[2], experiment, one_row_per_period)
    counts = outliers(result, experiment["reference"])
    assert counts["q1"] > 0 and counts["dq1"] > 0
