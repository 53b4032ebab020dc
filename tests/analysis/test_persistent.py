"""The "persistent variable" integration: its bookkeeping against the exact integral of a
constant rate, a law without states against plain solve_ivp, and its convergence to the
continuous-time reference as the solver's steps shrink."""

import numpy as np

from controller.analysis import runs
from controller.analysis.metrics import max_abs, max_deviation
from controller.analysis.persistent import simulate_persistent
from controller.analysis.plant import PlantModel
from controller.analysis.reference import reference_for_scenario, simulate_reference
from controller.cosim import build_law
from controller.trajectory import CosineTrajectory

TRAJECTORY = CosineTrajectory(amplitude=(1.5, 1.5), frequency=(1.0, 1.0), offset=(-1.5, -1.5))


class ConstantRateLaw:
    """Two states of constant rate (1, -2) and a stiff PD torque that depends on them, so that
    the explicit solver rejects steps and calls the function back in time."""

    trajectory = TRAJECTORY
    n_states = 2

    def initial_state(self):
        return np.zeros(2)

    def continuous(self, t, q, dq, x):
        qd, dqd, _ = (np.asarray(v) for v in TRAJECTORY.at(t))
        tau = -1e5 * (np.asarray(q) - qd) - 2e3 * (np.asarray(dq) - dqd) + 50.0 * np.asarray(x)
        return tuple(tau), np.array([1.0, -2.0])


def test_the_increments_add_up_to_rate_times_time_however_the_calls_go_back_and_forth():
    frame = simulate_persistent(PlantModel(), ConstantRateLaw(), 0.5)
    # (t - t_prev) summed over all calls telescopes to the last call's time, t_end
    np.testing.assert_allclose(frame.attrs["x_end"], [0.5, -1.0], rtol=1e-12)
    assert frame.attrs["backwards"] >= 1 and frame.attrs["calls"] > 10


def test_a_law_without_states_is_plain_solve_ivp():
    scenario = runs.load_with_overrides("fig5", {"run.duration": 0.2})
    plant = PlantModel.from_parameters(scenario.plant.overrides())
    ours = simulate_persistent(plant, build_law(scenario), 0.2)
    plain = simulate_reference(plant, build_law(scenario), 0.2, method="RK45", rtol=1e-3, atol=1e-6,
                               max_step=np.inf)
    np.testing.assert_allclose(ours[["e1", "e2"]].to_numpy(), plain[["e1", "e2"]].to_numpy(), rtol=0, atol=1e-15)


def test_it_converges_to_the_continuous_reference_at_first_order_as_the_steps_shrink():
    """Fig. 11 over 10 ms: with the steps bounded by 4 and 2 us the states' Riemann sums
    follow the true integrals; halving the bound halves the deviation."""
    duration = 0.01
    scenario = runs.load_with_overrides("fig11", {"run.duration": duration, "run.settling_time": 0.005})
    plant = PlantModel.from_parameters(scenario.plant.overrides())
    t_eval = np.linspace(0.0, duration, 101)
    reference = reference_for_scenario(scenario, t_eval=t_eval)
    deviation = {h: max_deviation(simulate_persistent(plant, build_law(scenario), duration, t_eval=t_eval,
                                                      max_step=h), reference)
                 for h in (4e-6, 2e-6)}
    size = max(max_abs(reference["e1"]), max_abs(reference["e2"]))
    assert deviation[4e-6] < 1e-4 * size
    assert 1.5 < deviation[4e-6] / deviation[2e-6] < 3.0
