"""The robustness study's summary, from a box sweep's results folder (docs/robustness.md).

Per case: how many runs diverged, the distribution of the tracking error (max |e| over the
whole run, which an initial error dominates, and over t >= run.settling_time, after the
transient), RMS error and peak torques; the worst samples, each with the ``run-scenario``
command that runs it again; and, for Saltelli's design, the first- and total-order Sobol
indices of every factor (SALib) on the study's metric, log10 of the error after the transient,
a diverged run counting as the error bound.

Everything here is a pure function of the results folder (the table, ``sweep.toml`` and
``box.toml``): the same folder gives the same files, byte for byte.
"""

from __future__ import annotations

import math
import shlex
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from controller.errors import InputError

QUANTILES = (0.5, 0.9, 0.99)
WORST_PER_CASE = 3
SOBOL_SEED = 1          # SALib's bootstrap of the confidence intervals
SOBOL_RESAMPLES = 200
FLOOR = 1e-12           # rad: log10 of a smaller error is taken at this


@dataclass(frozen=True)
class Study:
    folder: Path
    spec: object            # controller.sweep.spec.SweepSpec of kind "box"
    box: object             # its Box, the sweep's [fixed] included
    unit: np.ndarray        # the samples, (n, D)
    table: pd.DataFrame     # sweep.parquet
    error_bound: float      # rad

    @property
    def cases(self) -> tuple[str, ...]:
        return tuple(self.spec.box_cases)

    def rows(self, case: str) -> pd.DataFrame:
        """The case's rows, by sample."""
        return self.table[self.table["case"] == case].sort_values("sample")


def load_study(folder: str | Path) -> Study:
    """A box sweep's complete results; InputError (one line) for anything else."""
    from controller.sweep.spec import load_sweep_file

    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(folder, "(folder)", "no such folder")
    if not (folder / "sweep.toml").is_file() or not (folder / "sweep.parquet").is_file():
        raise InputError(folder, "(folder)", "not the results of run-sweep (no sweep.toml and sweep.parquet)")
    spec = load_sweep_file(folder / "sweep.toml")
    if spec.mode != "box":
        raise InputError(folder / "sweep.toml", "box", f"a sweep of kind [{spec.mode}], not a study of a box")
    box = spec.box.with_fixed(spec.fixed)
    unit = box.sample(spec.box_n, spec.box_seed, spec.box_method)
    table = pd.read_parquet(folder / "sweep.parquet")
    expected = len(unit) * len(spec.box_cases)
    if len(table) < expected:
        raise InputError(folder, "sweep.parquet", f"{expected - len(table)} of {expected} points have no result yet: "
                         "run the same run-sweep command again to finish")
    failed = int((table["status"] == "failed").sum())
    if failed:
        raise InputError(folder, "sweep.parquet", f"{failed} points failed (their reasons are in sweep.csv): "
                         "run-sweep --retry-failed runs them again")
    bound = float(box.scenario(unit[0], spec.box_cases[0]).run.error_bound)
    return Study(folder, spec, box, unit, table, bound)


def _largest(rows: pd.DataFrame, prefix: str) -> np.ndarray:
    return np.fmax(rows[f"{prefix}1"].to_numpy(float), rows[f"{prefix}2"].to_numpy(float))


def errors(rows: pd.DataFrame, settled: bool) -> np.ndarray:
    """max |e| of each run over both joints (``settled``: over t >= run.settling_time); inf
    for a run that diverged: it left the error bound, whatever it reached by then."""
    values = _largest(rows, "ss_max_abs_e" if settled else "max_abs_e")
    return np.where(rows["status"].to_numpy() == "diverged", np.inf, values)


def metric(rows: pd.DataFrame, bound: float) -> np.ndarray:
    """The study's metric: log10 of max |e| after the transient, a diverged run at the bound
    (so that it counts as the worst a run can be, and a few runs do not make all the variance)."""
    return np.log10(np.clip(errors(rows, settled=True), FLOOR, bound))


def _quantile(values: np.ndarray, q: float) -> float:
    # the sample's own value (no interpolation, so a quantile among diverged runs is inf)
    return float(np.quantile(values, q, method="inverted_cdf"))


def case_table(study: Study) -> pd.DataFrame:
    """One row per case: runs, diverged share, quantiles of max |e| (settled and whole run),
    and over the runs that did not diverge the median RMS error and the peak torques."""
    records = []
    for case in study.cases:
        rows = study.rows(case)
        ok = rows[rows["status"] == "ok"]
        record = {"case": case, "runs": len(rows), "diverged": int((rows["status"] == "diverged").sum())}
        record["diverged_share"] = record["diverged"] / len(rows)
        for settled, name in ((True, "ss_max_abs_e"), (False, "max_abs_e")):
            values = errors(rows, settled)
            for q in QUANTILES:
                record[f"{name}_p{round(q * 100)}"] = _quantile(values, q)
            record[f"{name}_max"] = float(values.max())
        record["rms_e_median"] = float(np.median(_largest(ok, "rms_e"))) if len(ok) else math.nan
        for joint in (1, 2):
            peaks = ok[f"max_abs_tau{joint}"].to_numpy(float)
            record[f"max_abs_tau{joint}_median"] = float(np.median(peaks)) if len(ok) else math.nan
            record[f"max_abs_tau{joint}_max"] = float(peaks.max()) if len(ok) else math.nan
        records.append(record)
    return pd.DataFrame(records)


def rerun_keys(study: Study, case: str, sample: int) -> dict:
    """The dotted keys that make sample ``sample`` of ``case`` from the base scenario."""
    return {**study.box.keys(study.unit[sample]), **study.box.cases[case]}


def rerun_command(study: Study, case: str, sample: int, out: str | None = None) -> str:
    """``run-scenario BASE --set KEY=VALUE ...`` of one point (values exact: repr of a float)."""
    argv = ["run-scenario", shown_path(study.box.base)]
    for key, value in rerun_keys(study, case, sample).items():
        argv += ["--set", f"{key}={_toml(value)}"]
    if out is not None:
        argv += ["--out", out]
    return shlex.join(argv)


def shown_path(path: Path) -> str:
    """A path inside this package's checkout relative to its root (where the commands are run
    from, and the same on every machine), any other path absolute."""
    root = Path(__file__).resolve().parents[2]
    path = Path(path).resolve()
    return str(path.relative_to(root)) if path.is_relative_to(root) else str(path)


def _toml(value) -> str:
    if isinstance(value, str):  # bare, as run-scenario reads a word TOML does not parse
        import tomllib
        try:
            tomllib.loads(f"v = {value}")
        except tomllib.TOMLDecodeError:
            if value.strip() == value and value:
                return value
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value)


def worst_table(study: Study, per_case: int = WORST_PER_CASE) -> pd.DataFrame:
    """The worst samples of each case: diverged first (earliest first), then by max |e| after
    the transient; each with its factors' values and the command that runs it again."""
    records = []
    for case in study.cases:
        rows = study.rows(case).copy()
        rows["_diverged"] = rows["status"] == "diverged"
        rows["_error"] = _largest(rows, "ss_max_abs_e")
        rows["_rank"] = np.where(rows["_diverged"], rows["t_end"], np.inf)
        rows = rows.sort_values(["_diverged", "_rank", "_error", "sample"], ascending=[False, True, False, True],
                                na_position="first", kind="mergesort")
        for rank, (_, row) in enumerate(rows.head(per_case).iterrows(), start=1):
            sample = int(row["sample"])
            records.append({
                "case": case, "rank": rank, "sample": sample, "status": row["status"],
                "t_end": float(row["t_end"]), "ss_max_abs_e": float(row["_error"]),
                "max_abs_e": float(max(row["max_abs_e1"], row["max_abs_e2"])),
                **{name: row[name] for name in study.box.names},
                "command": rerun_command(study, case, sample, out=f"results/study-worst/{case}-{sample}"),
            })
    return pd.DataFrame(records)


def sobol_indices(names: list[str], y: np.ndarray, seed: int = SOBOL_SEED,
                  resamples: int = SOBOL_RESAMPLES) -> pd.DataFrame:
    """First- and total-order Sobol indices with 95 % confidence (SALib, Saltelli's design
    without second order: y in the order of ``Box.sample(..., "saltelli")``'s rows)."""
    from SALib.analyze import sobol

    problem = {"num_vars": len(names), "names": list(names), "bounds": [[0.0, 1.0]] * len(names)}
    found = sobol.analyze(problem, np.asarray(y, dtype=float), calc_second_order=False,
                          num_resamples=resamples, conf_level=0.95, seed=seed)
    return pd.DataFrame({"factor": list(names), "S1": found["S1"], "S1_conf": found["S1_conf"],
                         "ST": found["ST"], "ST_conf": found["ST_conf"]})


def sobol_table(study: Study) -> pd.DataFrame | None:
    """Every case's indices on :func:`metric` (None unless the design is Saltelli's)."""
    if study.spec.box_method != "saltelli":
        return None
    frames = []
    for case in study.cases:
        y = metric(study.rows(case), study.error_bound)
        if np.ptp(y) == 0:  # every run alike (e.g. all diverged): no variance to share out
            frame = pd.DataFrame({"factor": study.box.names, "S1": math.nan, "S1_conf": math.nan,
                                  "ST": math.nan, "ST_conf": math.nan})
        else:
            frame = sobol_indices(study.box.names, y)
        frames.append(frame.assign(case=case)[["case", "factor", "S1", "S1_conf", "ST", "ST_conf"]])
    return pd.concat(frames, ignore_index=True)


# --- the files -------------------------------------------------------------------------------

def _g(value, digits: int = 3) -> str:
    if isinstance(value, str):
        return value
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    if isinstance(value, float) and math.isinf(value):
        return "diverged"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    return f"{value:.{digits}g}"


def _markdown(frame: pd.DataFrame, columns: dict[str, str]) -> list[str]:
    lines = ["| " + " | ".join(columns.values()) + " |", "|" + "---|" * len(columns)]
    for _, row in frame.iterrows():
        lines.append("| " + " | ".join(_g(row[c]) for c in columns) + " |")
    return lines


def summary_markdown(study: Study, cases: pd.DataFrame, worst: pd.DataFrame, sobol: pd.DataFrame | None) -> str:
    spec = study.spec
    n_samples = len(study.unit)
    lines = ["# Robustness study", "", spec.description, "",
             f"{n_samples} samples ({spec.box_method}, n = {spec.box_n}, seed = {spec.box_seed}) of the box "
             f"`{Path(study.box.source).name}` ({study.box.dimension} factors: {', '.join(study.box.names)}), "
             f"{len(study.cases)} cases, {len(study.table)} runs. max |e| is the larger joint's; "
             f"\"after the transient\" is over t >= run.settling_time; a diverged run left the error bound "
             f"({_g(study.error_bound)} rad). RMS e and peak torques are over the runs that did not diverge.", "",
             "## Per case", ""]
    table = cases.assign(diverged_pct=100 * cases["diverged_share"])
    lines += _markdown(table, {
        "case": "case", "runs": "runs", "diverged_pct": "diverged %",
        "ss_max_abs_e_p50": "after transient: median", "ss_max_abs_e_p90": "90 %", "ss_max_abs_e_p99": "99 %",
        "ss_max_abs_e_max": "max", "max_abs_e_p50": "whole run: median", "max_abs_e_p90": "90 %",
        "max_abs_e_p99": "99 %", "max_abs_e_max": "max", "rms_e_median": "RMS e median",
        "max_abs_tau1_median": "peak tau1 median", "max_abs_tau2_median": "peak tau2 median"})
    lines += ["", "Errors in rad, torques in N m.", "", "## Worst samples", ""]
    lines += _markdown(worst, {"case": "case", "rank": "rank", "sample": "sample", "status": "status",
                               "t_end": "t_end", "ss_max_abs_e": "after transient",
                               **{n: n for n in study.box.names}})
    lines += ["", "Each runs again with (`worst.csv` holds them all):", ""]
    for _, row in worst.iterrows():
        lines += [f"- {row['case']}, sample {row['sample']}:", "", f"      {row['command']}", ""]
    lines += ["## Sobol indices", ""]
    if sobol is None:
        lines += ["None: the design is not Saltelli's (`[box] method = \"saltelli\"`).", ""]
    else:
        lines += ["First-order (S1) and total (ST) indices of log10 max |e| after the transient (a diverged run "
                  "at the error bound), with their 95 % confidence half-widths (SALib, "
                  f"{SOBOL_RESAMPLES} bootstrap resamples, seed {SOBOL_SEED}).", ""]
        wide = sobol.assign(S1=[f"{_g(s, 2)} ± {_g(c, 1)}" for s, c in zip(sobol["S1"], sobol["S1_conf"])],
                            ST=[f"{_g(s, 2)} ± {_g(c, 1)}" for s, c in zip(sobol["ST"], sobol["ST_conf"])])
        for what in ("S1", "ST"):
            pivot = wide.pivot(index="factor", columns="case", values=what).loc[study.box.names, list(study.cases)]
            lines += [f"{what}:", ""] + _markdown(pivot.reset_index(), {"factor": "factor",
                                                                        **{c: c for c in study.cases}}) + [""]
    return "\n".join(lines)


OUTPUTS = ("summary.md", "cases.csv", "worst.csv", "sobol.csv")


def write_summary(study: Study, out: str | Path, command: str = "analyse-study") -> list[Path]:
    """Write summary.md, cases.csv, worst.csv and (Saltelli's design) sobol.csv into ``out``."""
    from controller import written

    out = Path(out)
    cases, worst, sobol = case_table(study), worst_table(study), sobol_table(study)
    texts = {"summary.md": summary_markdown(study, cases, worst, sobol) + "\n",
             "cases.csv": cases.to_csv(index=False), "worst.csv": worst.to_csv(index=False)}
    if sobol is not None:
        texts["sobol.csv"] = sobol.to_csv(index=False)
    paths = []
    for name, text in texts.items():
        paths.append(written.write_file(out / name, lambda p, t=text: p.write_text(t, encoding="utf-8"),
                                        command, "--out"))
    return paths
