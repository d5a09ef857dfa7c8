"""geta.control.LqrBalance: the Rust balance loop seen from Python, checked against a numpy/scipy
re-implementation of one step and against the exact discrete plant."""

import numpy as np
import pytest
import scipy.linalg as sla
from test_control_lqr import flat_foot_ab

from geta import control


def test_act_matches_scipy_reference_step():
    a, b = flat_foot_ab()
    loop = control.LqrBalance("sagittal_flat", a, b)
    # Defaults: Q = I but 1e4 on the leg length, R = 1e-2 I; Q_o = blkdiag(0, I), R_o = 1e-4 I.
    q = np.diag([1.0, 1, 1, 1e4, 1, 1, 1, 1])
    k = control.lqr(a, b, q, 1e-2 * np.eye(2)).K
    c = np.hstack([np.eye(4), np.zeros((4, 4))])
    q_o = np.diag([0.0, 0, 0, 0, 1, 1, 1, 1])
    p_o = sla.solve_continuous_are(a.T, c.T, q_o, 1e-4 * np.eye(4))
    f = p_o @ c.T / 1e-4
    np.testing.assert_allclose(loop.K, k, rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(loop.F, f, rtol=1e-8, atol=1e-9)
    x0 = np.array([0.01, 0.0, -0.01, 0.0, 0.05, 0.0, -0.05, 0.0])
    loop.reset(x0)
    y = np.array([0.012, 0.001, -0.011, 0.002])
    u = loop.act(y)
    np.testing.assert_allclose(u, np.clip(-k @ x0, -loop.u_limit, loop.u_limit), rtol=1e-12)
    # Next estimate: ZOH of dx̂/dt = (A − FC) x̂ + B u + F y over dt.
    n = 8
    aug = np.zeros((n + 6, n + 6))
    aug[:n, :n] = a - f @ c
    aug[:n, n : n + 2] = b
    aug[:n, n + 2 :] = f
    e = sla.expm(aug * loop.dt)
    want = e[:n, :n] @ x0 + e[:n, n : n + 2] @ u + e[:n, n + 2 :] @ y
    np.testing.assert_allclose(loop.estimate, want, rtol=1e-8, atol=1e-12)


def test_flat_loop_balances_the_linear_plant():
    a, b = flat_foot_ab()
    loop = control.LqrBalance("sagittal_flat", a, b)
    phi, gamma = control.discretize_zoh(a, b, loop.dt)
    x = np.array([0.02, 0.0, -0.02, 0.0, 0.3, 0.0, -0.3, 0.0])
    for _ in range(5000):
        u = loop.act(x[:4])
        assert np.all(np.abs(u) <= loop.u_limit)
        x = phi @ x + gamma @ u
    assert np.max(np.abs(x)) < 1e-3


def test_loop_validates_arguments():
    a, b = flat_foot_ab()
    with pytest.raises(ValueError, match="plane must be"):
        control.LqrBalance("lateral", a, b)
    with pytest.raises(ValueError, match="A must have shape"):
        control.LqrBalance("sagittal_geta", a, b)
    with pytest.raises(ValueError, match="l0"):
        control.LqrBalance("frontal", a[:4, :4], b[:4, :1])
    loop = control.LqrBalance("sagittal_flat", a, b)
    with pytest.raises(ValueError, match=r"y must have shape \(4,\)"):
        loop.act(np.zeros(3))
    with pytest.raises(ValueError, match="u_limit"):
        control.LqrBalance("sagittal_flat", a, b, u_limit=np.array([1.0, -1.0]))


def test_from_model_builds_the_env_core_models():
    a, b = flat_foot_ab()
    loop = control.LqrBalance.from_model("sagittal_flat")
    np.testing.assert_allclose(loop.K, control.LqrBalance("sagittal_flat", a, b).K, rtol=1e-8, atol=1e-8)
    geta = control.LqrBalance.from_model("sagittal_geta", {"ankle_height": 0.08})
    geta.act(np.zeros(3))
    np.testing.assert_allclose(geta.geta_desired_cop(np.array([0.0, 1.0])), [0.0, 1.0], atol=1e-12)
    frontal = control.LqrBalance.from_model("frontal", {"l0": 0.9})
    frontal.set_cop_reference(0.02)
    assert frontal.act(np.array([0.0, 0.0])).shape == (1,)
    assert frontal.frontal_desired_cop() == 0.0
    with pytest.raises(ValueError, match='unknown model parameter "mass"'):
        control.LqrBalance.from_model("sagittal_flat", {"mass": 1.0})
    with pytest.raises(ValueError, match="l0"):
        control.LqrBalance.from_model("frontal", {"l0": -1.0})
    with pytest.raises(ValueError, match="from_model"):
        loop.geta_desired_cop(np.zeros(2))
