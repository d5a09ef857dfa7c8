"""geta.control against scipy: CARE/LQR on the spec's flat-foot system and 100 random stabilizable
systems, expm and the ZOH discretization, the Kalman gain, and argument validation."""

import numpy as np
import pytest
import scipy.linalg as sla

from geta import control

G = 9.81


def flat_foot_ab():
    """Spec §1 linearization with the Ch. 3 parameters (spec §6)."""
    m0, i0, m1, i1, m2, i2, r0, l0 = 157.0, 20.0, 4.0, 0.05, 61.0, 12.0, 0.5, 0.8
    l1 = 2 * r0 + l0
    mm1 = m0 * r0**2 + 4 * m1 * r0**2 + m2 * l1**2
    mm2 = m2 * l0 * l1 + i2
    mm3 = m2 * l0**2 + i2
    inertia = i0 + i1 + i2
    g1 = (m1 + m2) * G * r0
    k = m2 * G * l0
    mass = np.array(
        [
            [mm1 + inertia, mm2 + i1, mm2, 0],
            [mm2 + i1, mm3 + i1, mm3, 0],
            [mm2, mm3, mm3, 0],
            [0, 0, 0, m2],
        ]
    )
    grav = -np.array([[g1 + k, k, k, 0], [k, k - g1, k, 0], [k, k, k, 0], [0, 0, 0, 0]])
    sel = np.array([[0, 0], [0, 0], [1, 0], [0, 1]], dtype=float)
    a = np.zeros((8, 8))
    a[:4, 4:] = np.eye(4)
    a[4:, :4] = -np.linalg.solve(mass, grav)
    b = np.zeros((8, 2))
    b[4:] = np.linalg.solve(mass, sel)
    return a, b


def rel(x, y):
    return np.linalg.norm(x - y) / np.linalg.norm(y)


def test_flat_foot_lqr_matches_scipy_and_spec():
    a, b = flat_foot_ab()
    q, r = np.eye(8), np.eye(2)
    res = control.lqr(a, b, q, r)
    p_ref = sla.solve_continuous_are(a, b, q, r)
    assert rel(res.P, p_ref) < 1e-8
    assert rel(res.K, np.linalg.solve(r, b.T @ p_ref)) < 1e-8
    k_spec = np.array(
        [
            [3945.28, 2361.66, 2377.86, 0, 2191.12, 967.553, 968.761, 0],
            [0, 0, 0, 1, 0, 0, 0, 11.0905],
        ]
    )
    np.testing.assert_allclose(res.K, k_spec, rtol=5e-6, atol=1e-6)
    eigs = np.sort_complex(np.linalg.eigvals(a - b @ res.K))
    # Two close pairs (-4.137/-4.070, -1.5146/-1.5106) are sensitive: LAPACK and nalgebra differ at 3e-8.
    np.testing.assert_allclose(np.sort_complex(res.closed_loop_eigenvalues), eigs, rtol=1e-7)
    k, p, e = res  # unpacks like a tuple
    assert k is res.K and p is res.P and e is res.closed_loop_eigenvalues


def random_stabilizable(rng, n, m):
    a = rng.standard_normal((n, n))
    b = rng.standard_normal((n, m))
    lq = rng.standard_normal((n, n))
    q = lq @ lq.T + 1e-3 * np.eye(n)
    lr = rng.standard_normal((m, m))
    r = lr @ lr.T + 0.1 * np.eye(m)
    return a, b, q, r


def care_residual(a, b, q, r, p):
    """Backward error of a CARE solution: the residual relative to the size of its terms."""
    pbrbp = p @ b @ np.linalg.solve(r, b.T @ p)
    residual = a.T @ p + p @ a - pbrbp + q
    scale = np.linalg.norm(q) + 2 * np.linalg.norm(a) * np.linalg.norm(p) + np.linalg.norm(pbrbp)
    return np.linalg.norm(residual) / scale


def test_hundred_random_systems_match_scipy():
    rng = np.random.default_rng(2024)
    worst = 0.0
    for trial in range(100):
        n = 2 + trial % 11
        m = 1 + trial % 3
        a, b, q, r = random_stabilizable(rng, n, m)
        p_ref = sla.solve_continuous_are(a, b, q, r)
        res = control.lqr(a, b, q, r)
        err = rel(res.P, p_ref)
        worst = max(worst, err)
        ours, scipys = care_residual(a, b, q, r, res.P), care_residual(a, b, q, r, p_ref)
        assert ours < 1e-10, f"trial {trial}, n={n}: CARE backward error {ours:.2e}"
        # On ill-conditioned systems (cond(P) ~ 4e8 in trial 87) scipy >= 1.17 itself is off by
        # more than 1e-8; there the disagreement must be scipy's, shown by a far larger residual.
        scipy_is_off = scipys > 1e3 * ours and err < 1e-6
        assert err < 1e-8 or scipy_is_off, f"trial {trial}, n={n}: rel err {err:.2e}"
        assert rel(control.solve_care(a, b, q, r), res.P) < 1e-12
        assert np.all(res.closed_loop_eigenvalues.real < 0)
    print(f"worst relative P error vs scipy over 100 systems: {worst:.2e}")


def test_kalman_gain_is_the_dual_lqr():
    a, _ = flat_foot_ab()
    c = np.hstack([np.eye(4), np.zeros((4, 4))])
    f = control.kalman_gain(a, c, np.eye(8), np.eye(4))
    p_o = sla.solve_continuous_are(a.T, c.T, np.eye(8), np.eye(4))
    assert rel(f, p_o @ c.T) < 1e-8
    spec = [-5.06108, -2.74603, -2.74603, -1.15722, -0.86603, -0.86603, -0.70596, -0.70596]
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(a - f @ c).real), spec, atol=2e-5)


@pytest.mark.parametrize("scale", [1e-3, 0.5, 3.0, 50.0])
def test_expm_and_zoh_match_scipy(scale):
    rng = np.random.default_rng(5)
    a = rng.standard_normal((6, 6)) * scale
    assert rel(control.expm(a), sla.expm(a)) < 1e-12
    b = rng.standard_normal((6, 2))
    phi, gamma = control.discretize_zoh(a, b, 0.01)
    aug = np.zeros((8, 8))
    aug[:6, :6], aug[:6, 6:] = a, b
    e = sla.expm(aug * 0.01)
    assert rel(phi, e[:6, :6]) < 1e-12 and rel(gamma, e[:6, 6:]) < 1e-12


def test_bad_arguments_raise_value_errors_naming_them():
    a, b = flat_foot_ab()
    q, r = np.eye(8), np.eye(2)
    with pytest.raises(ValueError, match="A must be a 2-D array"):
        control.lqr(np.zeros(8), b, q, r)
    with pytest.raises(ValueError, match="B must have shape"):
        control.lqr(a, b[:7], q, r)
    with pytest.raises(ValueError, match="Q must have shape"):
        control.lqr(a, b, np.eye(7), r)
    with pytest.raises(ValueError, match="R must be symmetric"):
        control.lqr(a, b, q, np.array([[1.0, 0.5], [0.0, 1.0]]))
    with pytest.raises(ValueError, match="Q must be symmetric positive semidefinite"):
        control.lqr(a, b, -q, r)
    with pytest.raises(ValueError, match="R must be symmetric positive definite"):
        control.lqr(a, b, q, np.zeros((2, 2)))
    with pytest.raises(ValueError, match="finite"):
        control.lqr(a * np.nan, b, q, r)
    with pytest.raises(ValueError, match="not stabilizable"):
        control.lqr(np.diag([1.0, -1.0]), np.array([[0.0], [1.0]]), np.eye(2), np.eye(1))
    with pytest.raises(ValueError, match="dt"):
        control.discretize_zoh(a, b, -1.0)
    with pytest.raises(ValueError, match="A must be a real 2-D array"):
        control.expm([["x"]])
