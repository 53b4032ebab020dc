"""The FMU's physics against docs/paper.md §1 written again here, a conservation law and an
independent integrator (SciPy)."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fmu_arm import Arm

TABLE_II = dict(m1=10.0, m2=5.0, l1=1.0, l2=1.0, lc1=0.5, lc2=0.5, I1=10 / 12, I2=5 / 12, g=9.81)


# --- docs/paper.md §1, re-written independently of fmu_src/model.c ---------------------------

def folded_link2(p):
    """Point payload at the tip of link 2 folded into link 2 (docs/fmu.md)."""
    m_load = p.get("m_load", 0.0)
    m2 = p["m2"] + m_load
    lc2 = (p["m2"] * p["lc2"] + m_load * p["l2"]) / m2
    I2 = p["I2"] + p["m2"] * (lc2 - p["lc2"]) ** 2 + m_load * (p["l2"] - lc2) ** 2
    return m2, lc2, I2


def mass_matrix(p, q):
    m2, lc2, I2 = folded_link2(p)
    # M of a two-link arm from the link inertias directly (not via the pi vector)
    a = p["m1"] * p["lc1"] ** 2 + p["I1"] + m2 * (p["l1"] ** 2 + lc2 ** 2 + 2 * p["l1"] * lc2 * np.cos(q[1])) + I2
    b = m2 * (lc2 ** 2 + p["l1"] * lc2 * np.cos(q[1])) + I2
    return np.array([[a, b], [b, m2 * lc2 ** 2 + I2]])


def coriolis(p, q, dq):
    m2, lc2, _ = folded_link2(p)
    h = m2 * p["l1"] * lc2 * np.sin(q[1])
    return np.array([[-h * dq[1], -h * (dq[0] + dq[1])], [h * dq[0], 0.0]])


def gravity(p, q):
    m2, lc2, _ = folded_link2(p)
    g = p["g"]
    g2 = m2 * lc2 * g * np.cos(q[0] + q[1])
    return np.array([(p["m1"] * p["lc1"] + m2 * p["l1"]) * g * np.cos(q[0]) + g2, g2])


def potential(p, q):
    """V with dV/dq = G: heights of the two centres of mass, angles from the horizontal."""
    m2, lc2, _ = folded_link2(p)
    return p["g"] * ((p["m1"] * p["lc1"] + m2 * p["l1"]) * np.sin(q[0]) + m2 * lc2 * np.sin(q[0] + q[1]))


def friction(p, dq):
    f = np.zeros(2)
    for i in range(2):
        fv, fc, fs = (p.get(f"{k}{i + 1}", 0.0) for k in ("fv", "fc", "fs"))
        v_s, v_t = p.get("v_s", 0.01), p.get("v_t", 1e-3)
        f[i] = fv * dq[i] + (fc + (fs - fc) * np.exp(-(dq[i] / v_s) ** 2)) * np.tanh(dq[i] / v_t)
    return f


def disturbance(p, t, d_ext=(0.0, 0.0)):
    return np.array([p.get(f"d_c{i}", 0.0) + p.get(f"d_a{i}", 0.0) * np.sin(p.get(f"d_w{i}", 0.0) * t)
                     + p.get(f"d_b{i}", 0.0) * np.sin(p.get(f"d_v{i}", 0.0) * t) + d_ext[i - 1] for i in (1, 2)])


def accelerations(p, q, dq, tau, t, d_ext=(0.0, 0.0)):
    """Eq. (1): ddq = M^-1 (tau - C dq - G - f - d)."""
    q, dq = np.asarray(q), np.asarray(dq)
    rhs = np.asarray(tau) - coriolis(p, q, dq) @ dq - gravity(p, q) - friction(p, dq) - disturbance(p, t, d_ext)
    return np.linalg.solve(mass_matrix(p, q), rhs)


# --- random draws --------------------------------------------------------------------------------

def random_arm(rng):
    """Random geometry, payload, friction and disturbance within physical ranges."""
    p = dict(m1=rng.uniform(1, 20), m2=rng.uniform(1, 10), l1=rng.uniform(0.3, 2), l2=rng.uniform(0.3, 2),
             I1=rng.uniform(0.01, 2), I2=rng.uniform(0.01, 1), g=rng.uniform(0, 12), m_load=rng.choice([0.0, rng.uniform(0, 5)]))
    p["lc1"], p["lc2"] = rng.uniform(0.05, 1) * p["l1"], rng.uniform(0.05, 1) * p["l2"]
    for i in (1, 2):
        p[f"fv{i}"], p[f"fc{i}"], p[f"fs{i}"] = rng.uniform(0, 5), rng.uniform(0, 5), rng.uniform(0, 8)
        p[f"d_c{i}"], p[f"d_a{i}"], p[f"d_b{i}"] = rng.uniform(-10, 10, 3)
        p[f"d_w{i}"], p[f"d_v{i}"] = rng.uniform(0, 20, 2)
    p["v_s"], p["v_t"] = rng.uniform(0.005, 0.5), rng.choice([1e-3, rng.uniform(1e-4, 0.1)])
    return p


def test_accelerations_equal_equation_1_at_1000_random_states(fmu2_path):
    """ddq right after initialisation is M^-1 (tau - C dq - G - f - d) at the start state and time."""
    rng = np.random.default_rng(20221)
    arm = Arm(fmu2_path, 2, initialize=False)
    try:
        worst = 0.0
        for _ in range(1000):
            p = random_arm(rng)
            q, dq = rng.uniform(-np.pi, np.pi, 2), rng.uniform(-3, 3, 2) * rng.choice([1.0, 0.01])
            tau, d_ext = rng.uniform(-100, 100, 2), rng.uniform(-5, 5, 2)
            t0 = rng.uniform(0, 10)
            arm.fmu.reset()
            arm.time = t0
            arm.set(**p, q1_start=q[0], q2_start=q[1], dq1_start=dq[0], dq2_start=dq[1])
            arm.initialize()
            arm.set(tau1=tau[0], tau2=tau[1], d_ext1=d_ext[0], d_ext2=d_ext[1])
            got = np.array(arm.get("ddq1", "ddq2"))
            want = accelerations(p, q, dq, tau, t0, d_ext)
            worst = max(worst, np.max(np.abs(got - want)) / np.max(np.abs(want)))
            np.testing.assert_allclose(arm.get("tau_f1", "tau_f2"), friction(p, dq), rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(arm.get("tau_d1", "tau_d2"), disturbance(p, t0, d_ext), rtol=1e-12, atol=1e-12)
        assert worst < 1e-10, f"largest relative deviation {worst:.3e}"
    finally:
        arm.close()


def test_ddq_output_after_a_step_is_the_derivative_at_the_final_state_and_time(fmu3_path):
    rng = np.random.default_rng(7)
    for _ in range(20):
        p = random_arm(rng)
        tau = rng.uniform(-50, 50, 2)
        with Arm(fmu3_path, 3, **p, q1_start=rng.uniform(-1, 1), dq2_start=rng.uniform(-1, 1)) as arm:
            arm.set(tau1=tau[0], tau2=tau[1])
            for _ in range(7):
                arm.step(3.3e-4)
            q1, q2, dq1, dq2, ddq1, ddq2 = arm.get("q1", "q2", "dq1", "dq2", "ddq1", "ddq2")
            (t_end,) = arm.get("time")
            want = accelerations(p, (q1, q2), (dq1, dq2), tau, t_end)
            np.testing.assert_allclose([ddq1, ddq2], want, rtol=1e-10, atol=1e-10 * np.max(np.abs(want)))


def total_energy(p, q, dq):
    q, dq = np.asarray(q), np.asarray(dq)
    return 0.5 * dq @ mass_matrix(p, q) @ dq + potential(p, q)


def test_passive_arm_conserves_total_energy_over_10_s(fmu2_path):
    """No torque, no friction, gravity on: relative energy drift below 1e-9 over 10 s at h_max = 1e-4."""
    p = dict(TABLE_II, m_load=1.5)
    q0, dq0 = (0.4, -0.7), (1.0, -2.0)
    with Arm(fmu2_path, 2, **p, h_max=1e-4, q1_start=q0[0], q2_start=q0[1], dq1_start=dq0[0], dq2_start=dq0[1]) as arm:
        e0 = total_energy(p, q0, dq0)
        energies, kinetic = [], []
        for k in range(1000):
            arm.fmu.doStep(k * 1e-2, 1e-2)
            q1, q2, dq1, dq2 = arm.get("q1", "q2", "dq1", "dq2")
            energies.append(total_energy(p, (q1, q2), (dq1, dq2)))
            kinetic.append(energies[-1] - potential(p, (q1, q2)))
    # the arm really swings (energy moves between kinetic and potential) ...
    assert max(kinetic) - min(kinetic) > 0.5 * abs(e0)
    drift = np.max(np.abs(np.array(energies) - e0)) / abs(e0)
    assert drift < 1e-9, f"relative energy drift {drift:.3e}"


def test_gravity_compensating_torque_holds_a_random_pose(fmu3_path):
    rng = np.random.default_rng(3)
    p = random_arm(rng)
    q = rng.uniform(-np.pi, np.pi, 2)
    p.update({k: 0.0 for k in p if k[:3] in ("d_c", "d_a", "d_b")})  # friction stays on: it is 0 at rest
    with Arm(fmu3_path, 3, **p, q1_start=q[0], q2_start=q[1]) as arm:
        tau = gravity(p, q)
        arm.set(tau1=tau[0], tau2=tau[1])
        for _ in range(100):
            arm.step(1e-2)
        q1, q2, dq1, dq2 = arm.get("q1", "q2", "dq1", "dq2")
    assert np.max(np.abs([q1 - q[0], q2 - q[1]])) < 1e-9
    assert np.max(np.abs([dq1, dq2])) < 1e-9
    # control: without the torque the same arm falls
    with Arm(fmu3_path, 3, **p, q1_start=q[0], q2_start=q[1]) as arm:
        arm.step(0.1)
        assert np.max(np.abs(np.array(arm.get("q1", "q2")) - q)) > 1e-3


def test_trajectory_matches_an_independent_high_order_integrator(fmu2_path):
    """Friction, payload and disturbance on, variable communication steps: the FMU's RK4 agrees with
    SciPy's DOP853 at tight tolerance, so sub-step times and held inputs are right."""
    rng = np.random.default_rng(11)
    p = random_arm(rng)
    tau = np.array([20.0, -5.0])
    x0 = np.array([0.3, -0.2, 0.5, 0.0])
    steps = rng.uniform(1e-5, 3e-3, 200)  # longer and shorter than h_max

    def rhs(t, x):
        return np.concatenate([x[2:], accelerations(p, x[:2], x[2:], tau, t)])

    with Arm(fmu2_path, 2, **p, h_max=2e-4, q1_start=x0[0], q2_start=x0[1], dq1_start=x0[2], dq2_start=x0[3]) as arm:
        arm.set(tau1=tau[0], tau2=tau[1])
        t = 0.0
        for h in steps:
            arm.fmu.doStep(t, h)
            t += h
        got = np.array(arm.get("q1", "q2", "dq1", "dq2"))
        (t_fmu,) = arm.get("time")
    assert t_fmu == t
    ref = solve_ivp(rhs, (0.0, t), x0, method="DOP853", rtol=1e-12, atol=1e-12).y[:, -1]
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-8 * (1 + np.max(np.abs(ref))))


def test_a_step_shorter_than_h_max_still_advances_the_state(fmu3_path):
    with Arm(fmu3_path, 3, **TABLE_II, h_max=1e-2, q1_start=0.2) as arm:
        arm.step(1e-5)
        q1, dq1 = arm.get("q1", "dq1")
        (t,) = arm.get("time")
    ddq0 = accelerations(TABLE_II, (0.2, 0.0), (0.0, 0.0), (0.0, 0.0), 0.0)
    assert t == 1e-5
    assert dq1 == pytest.approx(ddq0[0] * 1e-5, rel=1e-6)
    assert q1 == pytest.approx(0.2 + 0.5 * ddq0[0] * 1e-10, rel=1e-12)


def test_integrator_error_falls_with_the_fourth_power_of_h_max(fmu2_path):
    """RK4: halving h_max divides the error after 1 s by about 2^4 = 16 (reference: h_max / 16; measured
    about 13, the coarsest step being not quite asymptotic)."""
    # smooth dynamics (viscous friction only): the smoothed Coulomb sign is stiff near dq = 0
    plant = dict(TABLE_II, fv1=2.0, m_load=1.0, d_a1=5.0, d_w1=7.0, q1_start=0.5, dq2_start=2.0)

    def final_state(h_max):
        with Arm(fmu2_path, 2, **plant, h_max=h_max) as arm:
            arm.set(tau1=30.0, tau2=5.0)
            for k in range(10):
                arm.fmu.doStep(k * 0.1, 0.1)
            return np.array(arm.get("q1", "q2", "dq1", "dq2"))

    reference = final_state(0.02 / 16)
    errors = [np.max(np.abs(final_state(h) - reference)) for h in (0.02, 0.01, 0.005)]
    ratios = errors[0] / errors[1], errors[1] / errors[2]
    assert all(10 < r < 20 for r in ratios), (errors, ratios)  # order 3 would give 8, order 4 gives 16
    assert errors[0] > 1e-9  # the coarsest step really makes an error worth measuring
