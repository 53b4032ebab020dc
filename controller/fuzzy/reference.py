"""A scheduler (default Table 1) as a scikit-fuzzy control system: the reference the fast
evaluator is tested against.

Mamdani inference (docs/paper.md §7): AND = min, aggregation = max, centroid defuzzification;
8 evenly spaced triangles per variable (§A8); inputs outside the universe are clipped to it
(scikit-fuzzy's clip_to_bounds). One compute() costs milliseconds (docs/dependencies.md).
Uneven output centres are sampled with the same number of cells in every segment, so every peak
is a sample, as the fast evaluator assumes.
"""

from __future__ import annotations

import numpy as np
import skfuzzy as fuzz
from skfuzzy import control as ctrl

from .rules import (INPUT_POINTS, INPUTS, N_SETS, OUTPUT_POINTS, OUTPUTS, check_points,
                    set_names, triangle_breakpoints)


def _variable(kind, name: str, lo: float, hi: float, points: int):
    var = kind(np.linspace(lo, hi, points), name)
    for label, abc in zip(set_names(name), triangle_breakpoints(var.universe)):
        var[label] = fuzz.trimf(var.universe, abc)
    return var


def _uneven_variable(kind, name: str, centres, points: int):
    """Sets peaking at uneven centres on a universe of m cells per segment; the breakpoints are
    the universe's own samples (see triangle_breakpoints)."""
    m = (points - 1) // (N_SETS - 1)
    universe = np.concatenate([np.linspace(a, b, m + 1)[:-1] for a, b in zip(centres, centres[1:])]
                              + [[centres[-1]]])
    var = kind(universe, name)
    peaks = [float(v) for v in universe[::m]]
    left = [2 * peaks[0] - peaks[1]] + peaks[:-1]
    right = peaks[1:] + [2 * peaks[-1] - peaks[-2]]
    for label, abc in zip(set_names(name), zip(left, peaks, right)):
        var[label] = fuzz.trimf(var.universe, list(abc))
    return var


class _OrderedOnceControlSystem(ctrl.ControlSystem):
    """A ControlSystem that works out its rule firing order once.

    scikit-fuzzy 0.5.0 returns a new RuleOrderGenerator on every access of `rules`, so each
    compute() re-derives the order with networkx graph compositions (about 90 ms of the
    ~100 ms a compute() of these 64 rules costs). The order only matters for intermediate
    variables, which Table 1 has none of; inference and defuzzification are untouched.
    """

    @property
    def rules(self):
        generator = self.__dict__.get("_rule_order")
        if generator is None or generator._cached_graph is not self.graph:
            generator = self.__dict__["_rule_order"] = ctrl.controlsystem.RuleOrderGenerator(self)
        return generator


def paper_control_system(input_points: int = INPUT_POINTS,
                         output_points: int = OUTPUT_POINTS,
                         order_rules_once: bool = False, spec=None) -> ctrl.ControlSystem:
    """The 64 rules of a SchedulerSpec (default Table 1, docs/paper.md §7) over its universes.

    order_rules_once=True returns a ControlSystem subclass whose compute() skips scikit-fuzzy's
    per-call rule ordering (same results, ~10x faster; see _OrderedOnceControlSystem).
    """
    check_points(input_points, "input_points")
    check_points(output_points, "output_points")
    from .scheduler_file import SchedulerSpec, evenly_spaced
    spec = SchedulerSpec.table1() if spec is None else spec
    inputs = {n: _variable(ctrl.Antecedent, n, *spec.inputs[n], input_points) for n in INPUTS}
    outputs = {n: (_variable(ctrl.Consequent, n, *spec.universe(n), output_points)
                   if evenly_spaced(spec.centres[n])
                   else _uneven_variable(ctrl.Consequent, n, spec.centres[n], output_points))
               for n in OUTPUTS}
    for var in outputs.values():
        var.defuzzify_method = "centroid"
    table = spec.rules
    e1_sets, e2_sets = set_names("e1"), set_names("e2")
    rules = []
    for i, e1_set in enumerate(e1_sets):
        for j, e2_set in enumerate(e2_sets):
            consequents = [outputs[n][set_names(n)[table[i, j, o]]] for o, n in enumerate(OUTPUTS)]
            rules.append(ctrl.Rule(inputs["e1"][e1_set] & inputs["e2"][e2_set], consequents))
    system = ctrl.ControlSystem(rules)
    if order_rules_once:
        system.__class__ = _OrderedOnceControlSystem
    return system


def paper_simulation(**kwargs) -> ctrl.ControlSystemSimulation:
    """A ControlSystemSimulation of paper_control_system(); reuse one, building it is slow."""
    return ctrl.ControlSystemSimulation(paper_control_system(**kwargs), clip_to_bounds=True)


def simulation(spec, **kwargs) -> ctrl.ControlSystemSimulation:
    """A ControlSystemSimulation of a SchedulerSpec (see paper_control_system for kwargs)."""
    return paper_simulation(spec=spec, **kwargs)


def reference_gains(sim: ctrl.ControlSystemSimulation, e1: float, e2: float) -> tuple:
    """(alpha, beta, lambda, b1) from scikit-fuzzy for one input pair."""
    sim.input["e1"] = float(e1)
    sim.input["e2"] = float(e2)
    sim.compute()
    return tuple(float(sim.output[n]) for n in OUTPUTS)
