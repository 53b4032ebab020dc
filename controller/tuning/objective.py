"""The score of a candidate: one number per tuning scenario from its run's summary.json
(docs/formats.md), combined over the scenarios by their weights; lower is better."""

from __future__ import annotations

import math
import statistics


def _max_abs_e(s: dict) -> float:
    return max(s["max_abs_e1"], s["max_abs_e2"])


def _ss_max_abs_e(s: dict) -> float:
    return max(s["ss_max_abs_e1"], s["ss_max_abs_e2"])


def _ise(s: dict) -> float:
    # integral of e1^2 + e2^2 dt over the run: the mean square over its steps times its length
    return (s["rms_e1"] ** 2 + s["rms_e2"] ** 2) * s["t_end"]


METRIC_OF = {"max_abs_e": _max_abs_e, "ss_max_abs_e": _ss_max_abs_e, "ise": _ise}


def scenario_score(objective, status: str, summary: dict) -> float:
    """The metric of an ``ok`` run; ``divergence_score`` for a run that diverged or failed (or
    whose figure is not finite)."""
    if status != "ok":
        return float(objective.divergence_score)
    try:
        value = float(METRIC_OF[objective.metric](summary))
    except (KeyError, TypeError):
        return float(objective.divergence_score)
    return value if math.isfinite(value) else float(objective.divergence_score)


def combine(objective, scores: dict[str, float], weights: dict[str, float]) -> float:
    """``geometric_mean``: exp(sum w log s / sum w), a weighted sum of logs that keeps the
    metric's unit, so a scenario with errors ten times smaller counts as much; ``worst``: the
    largest w s; ``median``: the median of the scores (the mean of the middle two for an even
    count), weights unused: a training sample's typical run, divergences counted at their
    score."""
    if len(scores) == 1 and objective.combine == "geometric_mean":
        return next(iter(scores.values()))  # exactly, not through exp(log(s))
    if objective.combine == "worst":
        return max(weights[name] * s for name, s in scores.items())
    if objective.combine == "median":
        return float(statistics.median(scores.values()))
    total = sum(weights[name] for name in scores)
    logs = sum(weights[name] * math.log(max(s, 1e-300)) for name, s in scores.items())
    return math.exp(logs / total)
