"""The logged signals: one table, from which everything that names them is derived.

Derived from `SIGNALS` and `TOPICS` (docs/formats.md): the CSV columns (table order), the MCAP
topics with their schema names and fields, the descriptions in the MCAP schemas, the law's signal
array and the kernels' indices into it (the `law` rows, in table order), the assembly of a logged
row from the parts the master keeps of a step, and the summary's per-signal keys. Adding a signal:
docs/extending-signals.md.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

# Where a value comes from: the step's time, the plant FMU's outputs (same name), the law's
# signal array (filled by its kernel), the torque the law returned.
SOURCES = ("time", "plant", "law", "torque")

# Statistics over every control step that summary.json can hold, as key prefixes
# (`max_abs_e1`); see controller.cosim.stats.
STATISTICS = ("max_abs", "rms", "ss_max_abs")


@dataclass(frozen=True)
class Topic:
    """An MCAP topic and the name of its message schema (controller.cosim.mcap_log.schema_name)."""

    name: str
    schema: str


@dataclass(frozen=True)
class Signal:
    """One logged signal.

    `topic` is None for the time, which every MCAP message carries first. `note` is what the MCAP
    schema's description says after the unit ("rad, q1 - qd1"), kept as the files have always
    said it; `description` is the longer text for the documentation. `summary` lists the
    statistics of STATISTICS that summary.json gives for it (only for values the master has at
    every control step: e1, e2, tau1, tau2).
    """

    name: str
    unit: str
    source: str
    topic: str | None
    description: str
    note: str = ""
    summary: tuple[str, ...] = ()


# MCAP topics, in the order their channels are registered (and their messages written per row).
TOPICS: tuple[Topic, ...] = (
    Topic("/arm/joint_state", "twolink.JointState"),
    Topic("/arm/desired", "twolink.Desired"),
    Topic("/controller/torque", "twolink.Torque"),
    Topic("/controller/gains", "twolink.Gains"),
    Topic("/controller/estimates", "twolink.Estimates"),
    Topic("/plant/friction_disturbance", "twolink.FrictionDisturbance"),
)

_ERROR = ("max_abs", "rms", "ss_max_abs")

# The logged signals, in CSV column order (the fields of a topic follow the same order).
SIGNALS: tuple[Signal, ...] = (
    Signal("t", "s", "time", None, "time of the control step t_k = k h"),
    Signal("q1", "rad", "plant", "/arm/joint_state", "joint angle 1 at t_k"),
    Signal("q2", "rad", "plant", "/arm/joint_state", "joint angle 2 at t_k"),
    Signal("dq1", "rad/s", "plant", "/arm/joint_state", "joint velocity 1 at t_k"),
    Signal("dq2", "rad/s", "plant", "/arm/joint_state", "joint velocity 2 at t_k"),
    Signal("qd1", "rad", "law", "/arm/desired", "desired angle 1 at t_k"),
    Signal("qd2", "rad", "law", "/arm/desired", "desired angle 2 at t_k"),
    Signal("e1", "rad", "law", "/arm/desired", "tracking error of joint 1", "q1 - qd1", _ERROR),
    Signal("e2", "rad", "law", "/arm/desired", "tracking error of joint 2", "q2 - qd2", _ERROR),
    Signal("tau1", "N.m", "torque", "/controller/torque",
           "torque of joint 1, held over [t_k, t_k + h)", summary=("max_abs",)),
    Signal("tau2", "N.m", "torque", "/controller/torque",
           "torque of joint 2, held over [t_k, t_k + h)", summary=("max_abs",)),
    Signal("tau_f1", "N.m", "plant", "/plant/friction_disturbance",
           "friction torque on joint 1", "friction the plant applied"),
    Signal("tau_f2", "N.m", "plant", "/plant/friction_disturbance",
           "friction torque on joint 2", "friction the plant applied"),
    Signal("tau_d1", "N.m", "plant", "/plant/friction_disturbance",
           "disturbance torque on joint 1", "disturbance the plant applied"),
    Signal("tau_d2", "N.m", "plant", "/plant/friction_disturbance",
           "disturbance torque on joint 2", "disturbance the plant applied"),
    Signal("alpha", "-", "law", "/controller/gains",
           "gain alpha, fixed or from Table 1 (NaN: robust law)"),
    Signal("beta", "-", "law", "/controller/gains",
           "gain beta, fixed or from Table 1 (NaN: robust law)"),
    Signal("lambda", "-", "law", "/controller/gains",
           "gain lambda, fixed or from Table 1 (NaN: robust law)"),
    Signal("b1", "-", "law", "/controller/gains",
           "gain b1, fixed or from Table 1 (NaN: robust law)"),
    Signal("omega_hat", "N.m", "law", "/controller/estimates",
           "disturbance bound estimate omega_hat (eq. 14; NaN: robust law)"),
    Signal("f_hat1", "N.m", "law", "/controller/estimates", "friction estimate, joint 1 (eq. 13)"),
    Signal("f_hat2", "N.m", "law", "/controller/estimates", "friction estimate, joint 2 (eq. 13)"),
    Signal("d_hat1", "N.m", "law", "/controller/estimates",
           "disturbance estimate, joint 1 (eq. 13)"),
    Signal("d_hat2", "N.m", "law", "/controller/estimates",
           "disturbance estimate, joint 2 (eq. 13)"),
)


class NamedSignals(tuple):
    """A law's signals of one step, read by name: `sig["e1"]` (a table's own subclass knows the
    names: `SignalTable.law_signals`, `LawSignals` for TABLE).

    Subscripted rather than a NamedTuple's attributes because `lambda` is a keyword. Underneath
    it is a tuple of the values in table order, so that it is built and unpacked into a logged
    row about as cheaply as a plain tuple.
    """

    __slots__ = ()
    names: tuple[str, ...] = ()
    _index: dict[str, int] = {}

    def __getitem__(self, name: str) -> float:
        return tuple.__getitem__(self, self._index[name])

    def keys(self) -> tuple[str, ...]:
        return self.names

    def items(self):
        return zip(self.names, tuple.__iter__(self))

    def as_dict(self) -> dict[str, float]:
        return dict(self.items())

    def __repr__(self) -> str:
        return f"{type(self).__name__}({', '.join(f'{n}={v!r}' for n, v in self.items())})"


class SignalTable:
    """What is derived from a table of signals and topics (checked once, here)."""

    def __init__(self, signals: Sequence[Signal], topics: Sequence[Topic]):
        self.signals = tuple(signals)
        self.topics = tuple(topics)
        by_name = {}
        for s in self.signals:
            if not s.name.isidentifier():
                raise ValueError(f"signal {s.name!r}: a name must be an identifier (a-z, 0-9, _)")
            if s.name in by_name:
                raise ValueError(f"signal {s.name!r} is in the table twice")
            if s.source not in SOURCES:
                raise ValueError(f"signal {s.name!r}: source {s.source!r} is not one of {SOURCES}")
            if (s.topic is None) != (s.source == "time"):
                raise ValueError(f"signal {s.name!r}: the time, and only it, has no topic")
            for stat in s.summary:
                if stat not in STATISTICS:
                    raise ValueError(f"signal {s.name!r}: statistic {stat!r} is not one of "
                                     f"{STATISTICS}")
            by_name[s.name] = s
        self.by_name = by_name
        self.time = tuple(s.name for s in self.signals if s.source == "time")
        if len(self.time) != 1:
            raise ValueError(f"the table needs exactly one time signal, has {self.time}")
        topic_names = [t.name for t in self.topics]
        for s in self.signals:
            if s.topic is not None and s.topic not in topic_names:
                raise ValueError(f"signal {s.name!r}: topic {s.topic!r} is not in the topics")

        self.columns: tuple[str, ...] = tuple(s.name for s in self.signals)
        self.law: tuple[str, ...] = tuple(s.name for s in self.signals if s.source == "law")
        self.law_index: dict[str, int] = {name: i for i, name in enumerate(self.law)}
        self.torque: tuple[str, ...] = tuple(s.name for s in self.signals if s.source == "torque")
        # topic -> its fields after the time, in table order
        self.topic_fields: dict[str, tuple[str, ...]] = {
            t.name: tuple(s.name for s in self.signals if s.topic == t.name) for t in self.topics
        }
        for topic, fields in self.topic_fields.items():
            if not fields:
                raise ValueError(f"topic {topic!r} has no signal")
        self.schema_names: dict[str, str] = {t.name: t.schema for t in self.topics}
        # (key, statistic, signal) of summary.json, in table order
        self.summary_keys: tuple[tuple[str, str, str], ...] = tuple(
            (f"{stat}_{s.name}", stat, s.name) for s in self.signals for stat in s.summary
        )
        self.law_signals = type("LawSignals", (NamedSignals,),
                                {"__slots__": (), "names": self.law, "_index": self.law_index})

    def schema_description(self, name: str) -> str:
        """The comment of a field in the MCAP message schemas: the unit, then the note."""
        s = self.by_name[name]
        return f"{s.unit}, {s.note}" if s.note else s.unit


TABLE = SignalTable(SIGNALS, TOPICS)
LawSignals = TABLE.law_signals  # importable by this name (so it pickles)
