"""Scheduler files: round trip, Table 1 as the default file, the fast evaluator against
scikit-fuzzy and against Simpson's rule on random files, refusals, and a scenario that names a
scheduler file."""

import sys
import tomllib

import numpy as np
import pandas as pd
import pytest

from controller.errors import InputError
from controller.fuzzy import (SchedulerSpec, TABLE1_FILE, load_scheduler, paper_scheduler,
                              reference_gains, write_scheduler)
from controller.fuzzy.fast import fuzzy_gains
from controller.fuzzy.rules import OUTPUT_UNIVERSES, OUTPUTS

pytestmark = pytest.mark.filterwarnings("ignore:Passing more than 2 positional:DeprecationWarning")
COARSE = 7 * 100 + 1


def random_spec(seed: int) -> SchedulerSpec:
    """Random input universes (not centred on 0), uneven output centres, random consequents."""
    rng = np.random.default_rng(seed)
    inputs = {n: (-rng.uniform(0.001, 0.1), rng.uniform(0.001, 0.1)) for n in ("e1", "e2")}
    centres = {n: tuple(float(v) for v in np.cumsum(rng.uniform(0.05, 1.0, 8)) * rng.uniform(1, 300)
                        - rng.uniform(0, 300)) for n in OUTPUTS}
    return SchedulerSpec(f"random {seed}", inputs, centres, rng.integers(0, 8, (8, 8, 4)))


def test_a_written_scheduler_file_reads_back_as_the_same_spec_with_the_same_numbers(tmp_path):
    spec = random_spec(1)
    path = write_scheduler(spec, tmp_path / "s.toml")
    again = load_scheduler(path)
    assert again == spec
    assert again.sha256() == spec.sha256()
    rng = np.random.default_rng(2)
    a, b = spec.fast(COARSE), again.fast(COARSE)
    for e in rng.uniform(-0.12, 0.12, (200, 2)):
        assert a(*e) == b(*e)


def test_table1_file_holds_the_universes_of_the_paper_evenly_spaced():
    spec = SchedulerSpec.table1()
    assert spec.inputs == {"e1": (-0.05, 0.05), "e2": (-0.05, 0.05)}
    for n in OUTPUTS:
        lo, hi = OUTPUT_UNIVERSES[n]
        np.testing.assert_allclose(spec.centres[n], np.linspace(lo, hi, 8), rtol=0, atol=1e-12 * (hi - lo))


def test_table1_file_gives_the_numbers_of_the_evaluator_with_table1_written_in_bit_for_bit():
    # The evaluator's expression for evenly spaced sets, with Table 1's universes typed in here.
    table = SchedulerSpec.table1().rules.astype(np.int64)
    scale = [-0.05, 0.1 / 7, -0.05, 0.1 / 7]
    for n in OUTPUTS:
        lo, hi = OUTPUT_UNIVERSES[n]
        scale += [lo, (hi - lo) / 7, 1.0, *np.linspace(lo, hi, 8)]
    scale = np.array(scale)
    cells = [1000] * 4
    numbers = tuple(scale.tolist() + table.ravel().tolist() + cells)
    fast = paper_scheduler()
    for e in np.random.default_rng(3).uniform(-0.08, 0.08, (2000, 2)):
        assert fast(*e) == fuzzy_gains(float(e[0]), float(e[1]), numbers, 0)


@pytest.mark.parametrize("seed", [10, 11, 12])  # 3 x 700 = 2,100 inputs
def test_fast_evaluator_equals_scikit_fuzzy_on_random_scheduler_files(seed):
    spec = random_spec(seed)
    fast = spec.fast(COARSE)
    simulation = spec.reference(output_points=COARSE, order_rules_once=True)
    ranges = np.array([spec.universe(n)[1] - spec.universe(n)[0] for n in OUTPUTS])
    rng = np.random.default_rng(seed)
    (a1, b1), (a2, b2) = spec.inputs["e1"], spec.inputs["e2"]
    e = np.column_stack([rng.uniform(1.3 * a1, 1.3 * b1, 700), rng.uniform(1.3 * a2, 1.3 * b2, 700)])
    e[:8, 0] = np.linspace(a1, b1, 8)  # on the input peaks
    worst = np.zeros(4)
    for e1, e2 in e:
        ref = np.array(reference_gains(simulation, e1, e2))
        worst = np.maximum(worst, np.abs(np.array(fast(e1, e2)) - ref) / ranges)
    assert np.all(worst <= 1e-6), worst


def simpson_centroids(spec: SchedulerSpec, e1: float, e2: float) -> tuple[list[float], set]:
    """Each output's continuous centroid, from the aggregated membership itself: the max over
    all 64 rules of the rule's set clipped at its strength, integrated with Simpson's rule
    between consecutive corners (exact for a piecewise linear f and for x f). Also the kinds of
    crossing of neighbouring cut sets met ("both >= 1/2", "rising on top", "falling on top")."""
    eye = np.eye(8)

    def memberships(e, lo, hi):
        e = min(max(e, lo), hi)
        return np.array([np.interp(e, np.linspace(lo, hi, 8), eye[k]) for k in range(8)])

    w = np.minimum.outer(memberships(e1, *spec.inputs["e1"]), memberships(e2, *spec.inputs["e2"]))
    fired = [(w[i, j], i, j) for i in range(8) for j in range(8) if w[i, j] > 0]
    ts = np.unique([0.0, 0.5, 1.0] + [v for s, _, _ in fired for v in (s, 1.0 - s)])
    centroids, kinds = [], set()
    for o, n in enumerate(OUTPUTS):
        c = np.array(spec.centres[n])
        x = np.unique(np.concatenate([c[s] + ts * (c[s + 1] - c[s]) for s in range(7)]))
        x = x[(x >= c[0]) & (x <= c[-1])]
        xm = 0.5 * (x[1:] + x[:-1])

        def f(x):
            return np.max([np.minimum(s, np.interp(x, c, eye[spec.rules[i, j, o]]))
                           for s, i, j in fired], axis=0)

        h = np.diff(x)
        fx, fm = f(x), f(xm)
        area = np.sum(h / 6 * (fx[:-1] + 4 * fm + fx[1:]))
        moment = np.sum(h / 6 * (x[:-1] * fx[:-1] + 4 * xm * fm + x[1:] * fx[1:]))
        centroids.append(moment / area)
        cut = np.zeros(8)
        for s, i, j in fired:
            cut[spec.rules[i, j, o]] = max(cut[spec.rules[i, j, o]], s)
        for a, b in zip(cut, cut[1:]):
            if a > 0 and b > 0:
                kinds.add("both >= 1/2" if a >= 0.5 and b >= 0.5 else
                          "rising on top" if a <= b else "falling on top")
    return centroids, kinds


@pytest.mark.parametrize("seed", [None, 10, 11])  # Table 1, two random files
def test_exact_evaluator_equals_simpsons_rule_between_the_corners_of_the_aggregated_sets(seed):
    spec = SchedulerSpec.table1() if seed is None else random_spec(seed)
    exact = spec.fast(output_points=None)
    ranges = np.array([spec.universe(n)[1] - spec.universe(n)[0] for n in OUTPUTS])
    rng = np.random.default_rng(20 if seed is None else seed)
    (a1, b1), (a2, b2) = spec.inputs["e1"], spec.inputs["e2"]
    p1, p2 = np.linspace(a1, b1, 8), np.linspace(a2, b2, 8)
    e = np.column_stack([rng.uniform(1.3 * a1, 1.3 * b1, 150), rng.uniform(1.3 * a2, 1.3 * b2, 150)])
    # on an e1 peak with e2 halfway between two peaks: two rules of strength 1/2; and 0
    e[:16] = np.column_stack([p1[rng.integers(0, 8, 16)], 0.5 * (p2[:-1] + p2[1:])[rng.integers(0, 7, 16)]])
    e[16] = 0.0
    seen, worst = set(), np.zeros(4)
    for e1, e2 in e:
        centroids, kinds = simpson_centroids(spec, e1, e2)
        seen |= kinds
        worst = np.maximum(worst, np.abs(np.array(exact(e1, e2)) - centroids) / ranges)
    assert np.all(worst <= 1e-12), worst
    assert seen == {"both >= 1/2", "rising on top", "falling on top"}


BAD = [
    ("centres.alpha", lambda d: d["centres"].update(alpha=d["centres"]["alpha"][::-1]), "strictly increasing"),
    ("centres.beta", lambda d: d["centres"].update(beta=[1.0, 2.0]), "8 numbers"),
    ("inputs.e1", lambda d: d["inputs"].update(e1=[0.05, -0.05]), "lo < hi"),
    ("rules.b1", lambda d: d["rules"]["b1"][0].__setitem__(0, 9), "1..8"),
    ("rules.lambda", lambda d: d["rules"].update({"lambda": [[1] * 8] * 7}), "8 rows"),
    ("rules", lambda d: d.pop("rules"), "missing"),
    ("gain", lambda d: d.update(gain=1), "unknown key"),
    # a required key missing because it is mistyped: the mistyped key is named
    ("centers", lambda d: d.update(centers=d.pop("centres")), "unknown key (did you mean centres?)"),
    ("rules.lamda", lambda d: d["rules"].update(lamda=d["rules"].pop("lambda")),
     "unknown key (did you mean rules.lambda?)"),
]


@pytest.mark.parametrize("key, spoil, problem", BAD, ids=[b[0] for b in BAD])
def test_bad_scheduler_files_are_refused_naming_file_key_and_problem(tmp_path, key, spoil, problem):
    import tomli_w
    d = SchedulerSpec.table1().to_dict()
    spoil(d)
    path = tmp_path / "bad.toml"
    path.write_text(tomli_w.dumps(d))
    with pytest.raises(InputError) as exc:
        load_scheduler(path)
    assert exc.value.key == key and problem in exc.value.problem
    assert str(exc.value).startswith(f"{path}: {key}: ")


def test_a_missing_scheduler_file_is_refused(tmp_path):
    with pytest.raises(InputError, match="nothing.toml: file: "):
        load_scheduler(tmp_path / "nothing.toml")


def test_table1_is_the_committed_default_file():
    assert load_scheduler(TABLE1_FILE) == SchedulerSpec.table1()
    assert TABLE1_FILE.read_text() == SchedulerSpec.table1().to_toml()


def test_a_scenario_naming_a_scheduler_file_runs_its_gains(tmp_path, fmu2_path):
    """run-scenario with controller.scheduler: the logged gains are the fast evaluator's at the
    logged errors, and summary.json names the file and its SHA-256."""
    import hashlib
    import json
    import subprocess
    import tomllib

    import tomli_w
    table1 = SchedulerSpec.table1()
    # Table 1's rules with the output sets moved: uneven centres, narrower input universes.
    centres = {n: tuple(c + (0.3 * (k % 3 - 1) * (c1 - c0) / 7 if 0 < k < 7 else 0.0)
                        for k, (c, c0, c1) in enumerate(zip(table1.centres[n], [table1.centres[n][0]] * 8,
                                                            [table1.centres[n][-1]] * 8)))
               for n in OUTPUTS}
    spec = SchedulerSpec("moved", {"e1": (-0.02, 0.02), "e2": (-0.03, 0.03)}, centres, table1.rules)
    (tmp_path / "sched").mkdir()
    write_scheduler(spec, tmp_path / "sched" / "moved.toml")
    from pathlib import Path
    scenario = tomllib.loads((Path(__file__).parents[2] / "scenarios" / "fig13.toml").read_text())
    scenario["run"].update(duration=0.2, settling_time=0.1, log_every=1)
    scenario["controller"]["scheduler"] = "sched/moved.toml"
    (tmp_path / "s.toml").write_text(tomli_w.dumps(scenario))
    out = tmp_path / "out"
    run = subprocess.run([sys.executable, "-m", "controller.cosim.cli", str(tmp_path / "s.toml"),
                          "--out", str(out), "--quiet", "--fmu", str(fmu2_path)],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scheduler_sha256"] == hashlib.sha256(
        (tmp_path / "sched" / "moved.toml").read_bytes()).hexdigest()
    assert (out / "scheduler.toml").read_bytes() == (tmp_path / "sched" / "moved.toml").read_bytes()
    rows = pd.read_csv(out / "timeseries.csv")
    fast = spec.fast()
    gains = np.array([fast(e1, e2) for e1, e2 in zip(rows["e1"], rows["e2"])])
    np.testing.assert_array_equal(gains, rows[list(OUTPUTS)].to_numpy())
    assert not np.array_equal(gains[1:], np.array([paper_scheduler()(e1, e2) for e1, e2 in
                                                   zip(rows["e1"][1:], rows["e2"][1:])]))


def test_the_controller_fmu_parameters_carry_every_number_of_the_scheduler_file(tmp_path):
    """export-ssp (and the engines that run its SSP) give the controller FMU the scheduler's
    numbers: those of the file a scenario names, by the file's own keys, and Table 1's named
    explicitly or not at all alike."""
    import shutil

    from controller.controller_fmu import parameter_values
    from controller.cosim.scenario import scenario_from_dict
    spec = random_spec(4)
    write_scheduler(spec, tmp_path / "other.toml")
    shutil.copy(TABLE1_FILE, tmp_path / "t1.toml")
    base = {"run": {"duration": 1.0, "period": 1e-3}, "controller": {"law": "fuzzy"}}
    other = parameter_values(scenario_from_dict({**base, "controller": {"law": "fuzzy", "scheduler": "other.toml"}},
                                                tmp_path / "s.toml"))
    d = tomllib.loads((tmp_path / "other.toml").read_text())
    assert other["controller.scheduler.inputs.e2[2]"] == d["inputs"]["e2"][1]
    assert other["controller.scheduler.centres.lambda[5]"] == d["centres"]["lambda"][4]
    assert other["controller.scheduler.rules.b1[3,7]"] == d["rules"]["b1"][2][6]
    assert sum(n.startswith("controller.scheduler.") for n in other) == 2 * 2 + 4 * 8 + 4 * 64
    same = scenario_from_dict({**base, "controller": {"law": "fuzzy", "scheduler": "t1.toml"}},
                              tmp_path / "s.toml")
    assert parameter_values(same) == parameter_values(scenario_from_dict(base, tmp_path / "s.toml"))
