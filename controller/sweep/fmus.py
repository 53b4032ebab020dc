"""The plant FMU of each FMI version a sweep uses: built or read once in the client, so that
workers need no compiler and no shared disk (its bytes travel with the tasks,
:mod:`controller.sweep.task`), and started once there before any point runs, so that a bad FMU
is one line, not a failed row per point."""

from __future__ import annotations

import hashlib
from pathlib import Path

from controller.sweep.points import Point
from controller.sweep.spec import SweepError

# (SHA-256, FMI version, plant parameters) of FMUs already started in this process: a start
# costs 15-30 ms, which a notebook or benchmark running many sweeps need pay only once
_started: set[tuple[str, int, str]] = set()


def fmus_for(points: list[Point], source: str | Path,
             fmu_path: str | Path | None = None) -> dict[int, tuple[bytes, str, str]]:
    """{FMI version: (FMU bytes, SHA-256, path here)} for the versions the points use.

    ``fmu_path`` (``--fmu``) or, without it, ``fmu_src.build.ensure_fmu``; each FMU is then
    instantiated and initialised once with the plant parameters of the first point of its
    version. Raises SweepError (``<source>: --fmu: problem``) when it cannot be."""
    from controller.cosim.plant import FmuPlant, PlantError

    versions = sorted({p.fmi for p in points})
    key = "--fmu" if fmu_path is not None else "fmu"
    if fmu_path is not None and len(versions) > 1:
        raise SweepError(source, key, f"gives one FMU but the points use FMI versions {versions}")
    fmus = {}
    for version in versions:
        path = _fmu_file(version, source, fmu_path)
        content = path.read_bytes()
        sha = hashlib.sha256(content).hexdigest()
        first = next(p for p in points if p.fmi == version)
        plant = first.scenario.get("plant", {})
        started = (sha, version, repr(sorted(plant.items())))
        if started not in _started:
            try:
                FmuPlant(path, plant, stop_time=first.scenario["run"]["duration"], fmi=version).close()
            except PlantError as err:
                problem = (err.problem if err.key in ("fmu", "fmi")
                           else f"refused the plant of point {first.index}: {err}")
                raise SweepError(source, key, problem) from None
            _started.add(started)
        fmus[version] = (content, sha, str(path.resolve()))
    return fmus


def _fmu_file(version: int, source: str | Path, fmu_path: str | Path | None) -> Path:
    if fmu_path is not None:
        path = Path(fmu_path)
        if not path.is_file():
            raise SweepError(source, "--fmu", f"{path}: " + ("not a file" if path.exists() else "no such file"))
        return path
    from fmu_src.build import BuildError, ensure_fmu
    try:
        return Path(ensure_fmu(version))
    except (BuildError, OSError) as err:  # no compiler, build/ not writable, ...
        raise SweepError(source, "fmu", f"none given (--fmu), and building the FMI {version} FMU failed: {err}") from None
