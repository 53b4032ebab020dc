"""A scenario's SSP run in libcosim (libcosimpy), step by step, as rows like our master's.

libcosim steps every FMU and then exchanges values (Jacobi), on a clock of whole nanoseconds: the
plant gets the torque computed at t_{k-1} over [t_k, t_{k+1}] (at k = 0 the one computed from
the initial state, which libcosim exchanges after initialisation), and its communication points
are t_k = k n / 1e9 s for a period of n ns. Row k holds what our master logs at t_k: the plant's
outputs at t_k, the controller's response to them, and the torque the plant applied over the
step. libcosim runs FMI 2 FMUs only (docs/dependencies.md).
"""

from __future__ import annotations

from pathlib import Path

PLANT_OUTPUTS = ("q1", "q2", "dq1", "dq2", "ddq1", "ddq2", "tau_f1", "tau_f2", "tau_d1", "tau_d2")


class LibcosimRun:
    """An execution of one exported SSP; `step()` returns (y_k, signals_k, applied torque)."""

    def __init__(self, ssp_path: Path, signal_names: tuple[str, ...]):
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver

        log_output_level(CosimLogLevel.ERROR)
        self._execution = CosimExecution.from_ssp_file(str(ssp_path))
        index = {_text(info.name): info.index for info in self._execution.slave_infos()}
        self._plant, self._controller = index["arm"], index["controller"]
        plant_vr = self._references(self._plant)
        controller_vr = self._references(self._controller)
        self._y_refs = [plant_vr[n] for n in PLANT_OUTPUTS]
        self._tau_refs = [plant_vr[n] for n in ("tau1", "tau2")]
        self._signal_refs = [controller_vr[n] for n in signal_names]
        self._observer = CosimObserver.create_last_value()
        self._execution.add_observer(observer=self._observer)
        self._y = None

    def _references(self, slave: int) -> dict[str, int]:
        return {_text(v.name): v.reference for v in self._execution.slave_variables(slave)}

    def step(self):
        """Do one step of every FMU: (plant outputs at t_k, controller outputs at t_k, torque
        applied over [t_k, t_{k+1}]); raises RuntimeError when libcosim reports a failure."""
        if not self._execution.step():
            raise RuntimeError("libcosim: the step failed (an FMU returned an error)")
        read = self._observer.last_real_values
        y_next = read(self._plant, self._y_refs)
        y = self._y if self._y is not None else self._initial_outputs
        self._y = y_next
        return y, read(self._controller, self._signal_refs), read(self._plant, self._tau_refs)

    @property
    def _initial_outputs(self):
        raise NotImplementedError


def _text(value) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)
