import numpy as np
import pytest

from controller.trajectory import CosineTrajectory


@pytest.mark.parametrize("traj", [CosineTrajectory(), CosineTrajectory((2, 2), (2, 2), (-2, -2)),
                                  CosineTrajectory((0.3, -1.0), (3.0, 0.5), (0.1, 0.2))])
def test_derivatives_match_finite_differences(traj):
    h = 1e-5
    for t in np.linspace(0, 7, 15):
        q = lambda s: np.array(traj.at(s)[0])
        dq = lambda s: np.array(traj.at(s)[1])
        np.testing.assert_allclose(traj.at(t)[1], (q(t + h) - q(t - h)) / (2 * h), atol=1e-8)
        np.testing.assert_allclose(traj.at(t)[2], (dq(t + h) - dq(t - h)) / (2 * h), atol=1e-7)


@pytest.mark.parametrize("traj", [CosineTrajectory(), CosineTrajectory((2, 2), (2, 2), (-2, -2))])
def test_paper_trajectories_start_at_rest_at_zero(traj):
    qd, dqd, _ = traj.at(0.0)
    assert qd == (0.0, 0.0) and dqd == (0.0, 0.0)


def test_values_are_plain_float_pairs():
    qd, dqd, ddqd = CosineTrajectory(amplitude=[1, 1]).at(0.3)
    assert all(type(v) is float for v in (*qd, *dqd, *ddqd))


def test_bad_parameters_are_refused_with_their_name():
    with pytest.raises(ValueError, match="amplitude"):
        CosineTrajectory(amplitude=(1.0,))
    with pytest.raises(ValueError, match="offset"):
        CosineTrajectory(offset=(float("nan"), 0.0))
