"""The plant FMU's FMI-LS-REF references (docs/fmu.md#references): short runs of the paper's scenarios as
experiments any FMI importer can replay without our controller, and what the plant did in them.

For each run NAME (a scenario of the checkout's scenarios/, cut to `DURATION`), under `FOLDER` in the FMU:

- ``NAME_in.csv`` (role experiment): the inputs the plant received, one value per control period held over
  it, each change written as two rows at the same time (the value before, then the value after), which is
  how FMI importers such as FMPy read a step in an input table;
- ``NAME.ssv`` (role parameter): the scenario's plant parameters, an SSP 1.0 parameter set;
- ``NAME_ref.opt`` (role experiment): start, stop, step and tolerance in the FMI cross-check's format;
- ``NAME_ref.csv`` (role result): the motion it produced (q, dq) and the disturbance it applied (tau_d),
  every `OUTPUT_EVERY` control periods;

and ``fmi-ls-manifest.xml`` lists them, the four files of a run labelled ``run:NAME``. The numbers come
from `run-scenario`'s own loop (controller.cosim.master) with the FMU being built; both FMI versions get
the same files (they give the same numbers). A run is made once per content (plant sources, controller
package, scenario) and kept in the user's cache, so a rebuild costs only reading it back.
"""

from __future__ import annotations

import hashlib
import os
import secrets
import shutil
from pathlib import Path
from xml.sax.saxutils import quoteattr

LS_NAME = "org.fmi-standard.fmi-ls-ref"
LS_VERSION = "1.0.0-alpha.1"
LS_DESCRIPTION = "Layered Standard providing information on related files included in an FMU."
FOLDER = f"extra/{LS_NAME}"
MANIFEST = "fmi-ls-manifest.xml"

RUNS = ("fig4", "fig11", "fig19")  # the robust law, the adaptive law with disturbance, the fuzzy law
# 0.2 s of each: FMPy looks up the next input event by a linear scan of all of them, so a replay costs
# quadratically in the control periods (0.5 s at 1e-4 s: 9 s a replay; 0.2 s: under 2 s).
DURATION = 0.2
OUTPUT_EVERY = 10  # reference outputs every 10 control periods (1 ms at the scenarios' 1e-4 s)
INPUTS = ("tau1", "tau2", "d_ext1", "d_ext2")
OUTPUTS = ("q1", "q2", "dq1", "dq2", "tau_d1", "tau_d2")
REL_TOL = 1e-6  # the cross-check format requires it; the plant's fixed-step RK4 ignores it

_CACHE_FORMAT = b"fmi-ls-ref 1"  # bump when what this module writes changes


def scenarios_dir() -> Path | None:
    """The checkout's scenarios/ (an installed copy has none: its FMUs carry no references)."""
    from fmu_src.build import repository_root

    root = repository_root()
    return root / "scenarios" if root is not None and (root / "scenarios").is_dir() else None


def _package_files(folder: Path):
    return sorted(p for p in folder.rglob("*.py") if "__pycache__" not in p.parts)


def cache_key(scenarios: Path) -> str:
    """Of everything the references depend on: the plant's sources, the controller package, the scenarios."""
    import controller
    from fmu_src.build import SOURCE_DIR, _sources_digest

    digest = hashlib.sha256(_CACHE_FORMAT + _sources_digest(SOURCE_DIR).encode())
    package = Path(controller.__file__).resolve().parent
    for path in _package_files(package) + [scenarios / f"{name}.toml" for name in RUNS]:
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()[:20]


def cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "twolink-robust-fuzzy" / "references"


def _number(x: float) -> str:
    """Shortest text that reads back as the same double (integers without '.0')."""
    return "0" if x == 0 else repr(float(x)).removesuffix(".0")


def _csv(header, rows) -> bytes:
    lines = [",".join(header)] + [",".join(_number(v) for v in row) for row in rows]
    return ("\n".join(lines) + "\n").encode()


class _Rows:
    """What master.simulate hands its recorder, kept: the logged rows (logs.ROW_LAYOUT)."""

    def __init__(self):
        self.blocks = []

    def rows(self, block):
        self.blocks.append(block)

    def statistics(self, stats):
        pass

    def progress(self, k):
        pass

    def loop_started(self, k):
        pass


def _run(name: str, scenarios: Path, fmu: Path):
    """The scenario cut to DURATION plus one output interval (so that the state at DURATION is in it), run
    by run-scenario's Python loop with the law as written (no compiled code to build first), every step
    logged; returns (scenario, {column of logs.ROW_LAYOUT: array})."""
    import numpy as np

    from controller.cosim import logs, master
    from controller.cosim.scenario import load_scenario, override
    from controller.laws.registry import build_law
    from fmpy import read_model_description

    # in the FMI version of the FMU given, whatever the file's run.fmi: the first build may be FMI 3's
    fmi = int(read_model_description(str(fmu), validate=False).fmiVersion.split(".")[0])
    scenario = load_scenario(scenarios / f"{name}.toml")
    scenario = override(scenario, {"run.duration": DURATION + OUTPUT_EVERY * scenario.run.period, "run.log_every": 1,
                                   "run.fmi": fmi})
    law, kept = build_law(scenario), _Rows()
    with master._open(scenario, fmu) as plant:
        law.reset()
        outcome = master.simulate(law, master._stepper(plant, scenario.run), plant.read_outputs(), scenario.run,
                                  kept, master._StopOnSignal())
    if outcome.status != "ok":
        raise RuntimeError(f"reference run {name}: {outcome.status} ({outcome.reason})")
    rows = np.concatenate(kept.blocks)
    return scenario, {column: rows[:, i] for i, column in enumerate(logs.ROW_LAYOUT)}


def run_files(name: str, scenario, series) -> dict[str, bytes]:
    """The four files of one run, from its logged rows (row k: the state at t_k = k h and the torque held
    over [t_k, t_k + h], as in timeseries.csv)."""
    import numpy as np

    period = scenario.run.period
    steps = round(DURATION / period)
    t = series["t"][: steps + 1]
    held = np.column_stack([series["tau1"], series["tau2"]])[:steps]
    inputs = [(t[0], *held[0], 0.0, 0.0)]
    for k in range(1, steps):
        inputs += [(t[k], *held[k - 1], 0.0, 0.0), (t[k], *held[k], 0.0, 0.0)]
    inputs.append((t[steps], *held[steps - 1], 0.0, 0.0))
    outputs = np.column_stack([series[c] for c in ("t", *OUTPUTS)])[: steps + 1 : OUTPUT_EVERY]
    stop = _number(t[steps])
    options = (f"StartTime,0\nStopTime,{stop}\nStepSize,{_number(period)}\nRelTol,{_number(REL_TOL)}\n")
    parameters = "\n".join(f'      <ssv:Parameter name={quoteattr(k)}><ssv:Real value="{_number(v)}"/></ssv:Parameter>'
                           for k, v in scenario.plant.overrides().items())
    ssv = ('<?xml version="1.0" encoding="UTF-8"?>\n'
           '<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
           f'version="1.0" name={quoteattr(name)}>\n  <ssv:Parameters>\n'
           + (parameters + "\n" if parameters else "") + "  </ssv:Parameters>\n</ssv:ParameterSet>\n")
    return {f"{name}_in.csv": _csv(("time", *INPUTS), inputs), f"{name}.ssv": ssv.encode(),
            f"{name}_ref.opt": options.encode(), f"{name}_ref.csv": _csv(("time", *OUTPUTS), outputs)}


def _related(name: str, description: str) -> list[str]:
    entries = [("text/csv", f"{name}_in.csv", "experiment", (f"{description}: the plant's inputs, held over each "
                                                          "control period (a change is two rows at the same time)")),
               ("application/x-ssp-parameter-set", f"{name}.ssv", "parameter", f"{description}: plant parameters"),
               ("text/plain", f"{name}_ref.opt", "experiment", (f"{description}: start, stop and step time "
                                                             "(FMI cross-check options)")),
               ("text/csv", f"{name}_ref.csv", "result", f"{description}: outputs the plant gave")]
    return [f"    <Related type={quoteattr(kind)} source={quoteattr(source)} role={quoteattr(role)} "
            f"description={quoteattr(text)}>\n        <Label name={quoteattr('run:' + name)}/>\n    </Related>"
            for kind, source, role, text in entries]


def manifest(descriptions: dict[str, str]) -> bytes:
    """fmi-ls-manifest.xml for the runs {name: description}."""
    related = [line for name, text in descriptions.items() for line in _related(name, text)]
    return ('<?xml version="1.0" encoding="UTF-8"?>\n<fmiReferences\n'
            '    xmlns:fmi-ls="http://fmi-standard.org/fmi-ls-manifest"\n'
            f'    fmi-ls:fmi-ls-name="{LS_NAME}"\n    fmi-ls:fmi-ls-version="{LS_VERSION}"\n'
            f'    fmi-ls:fmi-ls-description={quoteattr(LS_DESCRIPTION)}>\n'
            + "\n".join(related) + "\n</fmiReferences>\n").encode()


def generate(fmu: Path, scenarios: Path) -> dict[str, bytes]:
    """Run the reference runs with `fmu`; {file name under FOLDER: bytes}."""
    files, descriptions = {}, {}
    for name in RUNS:
        scenario, series = _run(name, scenarios, fmu)
        files.update(run_files(name, scenario, series))
        descriptions[name] = f"{name}, first {DURATION:g} s ({scenario.description})"
    files[MANIFEST] = manifest(descriptions)
    return files


def references(fmu: Path) -> dict[str, bytes]:
    """{path in the FMU: bytes} of the references, made with `fmu` (an FMU of this build without them) or
    read from the cache; {} when there are no scenarios to run (an installed copy)."""
    scenarios = scenarios_dir()
    if scenarios is None:
        return {}
    folder = cache_dir() / cache_key(scenarios)
    names = [MANIFEST] + [f"{n}{suffix}" for n in RUNS for suffix in ("_in.csv", ".ssv", "_ref.opt", "_ref.csv")]
    if not all((folder / n).is_file() for n in names):
        files = generate(fmu, scenarios)
        folder.parent.mkdir(parents=True, exist_ok=True)
        aside = folder.parent / f".{folder.name}.{os.getpid()}.{secrets.token_hex(4)}"
        aside.mkdir()
        try:
            for name, data in files.items():
                (aside / name).write_bytes(data)
            try:
                aside.rename(folder)  # atomic; a parallel build that got there first wins
            except OSError:
                if not folder.is_dir():
                    raise
        finally:
            if aside.exists():
                shutil.rmtree(aside)
    return {f"{FOLDER}/{n}": (folder / n).read_bytes() for n in names}
