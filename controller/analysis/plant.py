"""The plant of the FMU written again in Python, for the continuous-time reference:

    M(q) q'' + C(q, q') q' + G(q) + f(q') + d(t) = tau                (eq. 1, docs/paper.md §1)

with the friction and disturbance of the plant FMU (docs/fmu.md) per joint i:

    f_i = fv_i dq_i + (fc_i + (fs_i - fc_i) exp(-(dq_i / v_s)^2)) tanh(dq_i / v_t)
    d_i = d_c_i + d_a_i sin(d_w_i t) + d_b_i sin(d_v_i t)

M, C, G come from controller.dynamics (payload folded into link 2 by ArmParameters.pi()).
Parameter names and defaults are those of the FMU (fmu_src/variables.py, docs/fmu-variables.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from controller.dynamics import ArmParameters, coriolis, gravity, mass_matrix
from fmu_src.variables import DEFAULTS as _FMU

_ARM_KEYS = ("m1", "m2", "l1", "l2", "lc1", "lc2", "I1", "I2", "g", "m_load")


def _pair(pattern: str) -> tuple[float, float]:
    """The FMU's defaults of a per-joint parameter, joint 1 then 2 (``"fv{}"``: fv1, fv2)."""
    return (_FMU[pattern.format(1)], _FMU[pattern.format(2)])

_PER_JOINT = ("fv", "fc", "fs", "d_c", "d_a", "d_w", "d_b", "d_v")
# FMU parameters with no effect on the physics (the solver's step bound).
_SOLVER_KEYS = ("h_max",)


@dataclass(frozen=True)
class PlantModel:
    """The arm with friction and disturbance, each per-joint parameter a pair (joint 1, 2)."""

    arm: ArmParameters = field(default_factory=ArmParameters)
    fv: tuple[float, float] = _pair("fv{}")
    fc: tuple[float, float] = _pair("fc{}")
    fs: tuple[float, float] = _pair("fs{}")
    v_s: float = _FMU["v_s"]
    v_t: float = _FMU["v_t"]
    d_c: tuple[float, float] = _pair("d_c{}")
    d_a: tuple[float, float] = _pair("d_a{}")
    d_w: tuple[float, float] = _pair("d_w{}")
    d_b: tuple[float, float] = _pair("d_b{}")
    d_v: tuple[float, float] = _pair("d_v{}")
    q_start: tuple[float, float] = _pair("q{}_start")
    dq_start: tuple[float, float] = _pair("dq{}_start")

    @classmethod
    def from_parameters(cls, values: dict) -> "PlantModel":
        """From FMU parameter names (docs/fmu-variables.md: m1, m_load, fv1, d_c2, q1_start, ...),
        as in a scenario's [plant] table; names not given keep the FMU's defaults."""
        values = dict(values)
        for key in _SOLVER_KEYS:
            values.pop(key, None)
        arm = ArmParameters(**{k: float(values.pop(k)) for k in _ARM_KEYS if k in values})
        kwargs: dict = {"arm": arm}
        defaults = cls()
        for name in _PER_JOINT:
            pair = list(getattr(defaults, name))
            for j in (1, 2):
                if f"{name}{j}" in values:
                    pair[j - 1] = float(values.pop(f"{name}{j}"))
            kwargs[name] = tuple(pair)
        for name in ("v_s", "v_t"):
            if name in values:
                kwargs[name] = float(values.pop(name))
        for name, prefix in (("q_start", "q"), ("dq_start", "dq")):
            pair = list(getattr(defaults, name))
            for j in (1, 2):
                if f"{prefix}{j}_start" in values:
                    pair[j - 1] = float(values.pop(f"{prefix}{j}_start"))
            kwargs[name] = tuple(pair)
        if values:
            raise ValueError(f"unknown plant parameter(s): {', '.join(sorted(values))}")
        return cls(**kwargs)

    @property
    def pi(self) -> np.ndarray:
        return np.asarray(self.arm.pi(), dtype=float)

    def friction(self, dq) -> np.ndarray:
        """f(q') per joint (docs/fmu.md: viscous + Coulomb/Stribeck, tanh-smoothed)."""
        out = np.empty(2)
        for i in range(2):
            v = float(dq[i])
            stribeck = self.fc[i] + (self.fs[i] - self.fc[i]) * math.exp(-(v / self.v_s) ** 2)
            out[i] = self.fv[i] * v + stribeck * math.tanh(v / self.v_t)
        return out

    def disturbance(self, t: float) -> np.ndarray:
        """d(t) per joint: d_c + d_a sin(d_w t) + d_b sin(d_v t)."""
        return np.array([
            self.d_c[i] + self.d_a[i] * math.sin(self.d_w[i] * t) + self.d_b[i] * math.sin(self.d_v[i] * t)
            for i in range(2)
        ])

    def acceleration(self, t: float, q, dq, tau) -> np.ndarray:
        """q'' = M(q)^-1 (tau - C(q, q') q' - G(q) - f(q') - d(t))    (eq. 1)."""
        pi = self.pi
        rhs = (np.asarray(tau, dtype=float) - coriolis(pi, q, dq) @ np.asarray(dq, dtype=float)
               - gravity(pi, q, self.arm.g) - self.friction(dq) - self.disturbance(t))
        return np.linalg.solve(mass_matrix(pi, q), rhs)

    def energy(self, q, dq) -> float:
        """Kinetic plus potential energy, 1/2 q'^T M q' + U(q) with
        U = (pi4 + pi5) g sin q1 + pi6 g sin(q1 + q2), so that dU/dq = G(q) of docs/paper.md §1."""
        pi = self.pi
        dq = np.asarray(dq, dtype=float)
        kinetic = 0.5 * dq @ mass_matrix(pi, q) @ dq
        g = self.arm.g
        potential = (pi[3] + pi[4]) * g * math.sin(q[0]) + pi[5] * g * math.sin(q[0] + q[1])
        return float(kinetic + potential)

