"""geta.contact.contact_forces against clarabel's Python package, and its input validation."""

from __future__ import annotations

import clarabel
import numpy as np
import pytest
import scipy.sparse as sp

from geta.contact import contact_forces

MASS, GRAVITY = 65.0, 9.81


def frame(n):
    n = n / np.linalg.norm(n)
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    t1 = np.cross(n, helper)
    t1 /= np.linalg.norm(t1)
    return np.column_stack([n, t1, np.cross(n, t1)])


def point_columns(p, e):
    """[E; [p x] E] for a contact point p with frame E = [n, t1, t2]."""
    return np.vstack([e, np.cross(p, e.T).T])


def rot(roll, pitch, yaw):
    cr, sr, cp, s_p, cy, sy = (
        np.cos(roll),
        np.sin(roll),
        np.cos(pitch),
        np.sin(pitch),
        np.cos(yaw),
        np.sin(yaw),
    )
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, s_p], [0, 1, 0], [-s_p, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def foot_soles(rng, feet):
    cols = []
    for foot in range(feet):
        side = 0.0 if feet == 1 else (0.1 if foot == 0 else -0.1)
        center = np.array([rng.uniform(-0.15, 0.15), side + rng.uniform(-0.05, 0.05), -0.9])
        r = rot(rng.uniform(-0.14, 0.14), rng.uniform(-0.14, 0.14), rng.uniform(-0.5, 0.5))
        e = frame(r[:, 2])
        for dx, dy in [(0.13, 0.05), (0.13, -0.05), (-0.09, 0.05), (-0.09, -0.05)]:
            cols.append(point_columns(center + r @ np.array([dx, dy, 0.0]), e))
    return np.hstack(cols)


def random_points(rng, n):
    return np.hstack([point_columns(rng.uniform(-0.5, 0.5, 3), frame(rng.normal(size=3))) for _ in range(n)])


def problem(rng, index):
    mu = rng.uniform(0.3, 1.0)
    g = foot_soles(rng, 1 + index % 2) if index % 3 < 2 else random_points(rng, 2 + index % 7)
    n = g.shape[1] // 3
    kind = index % 4
    if kind == 0:  # reachable: G f for random cone forces of about body weight
        f1 = rng.uniform(0, 2 * MASS * GRAVITY / n, n)
        rad, phi = mu * f1 * np.sqrt(rng.uniform(size=n)), rng.uniform(0, 2 * np.pi, n)
        w = g @ np.column_stack([f1, rad * np.cos(phi), rad * np.sin(phi)]).ravel()
    elif kind in (1, 2):  # body weight with a random acceleration and moment
        w = np.concatenate([MASS * (rng.uniform(-5, 5, 3) + [0, 0, GRAVITY]), rng.uniform(-60, 60, 3)])
    else:
        w = rng.normal(size=6) * MASS * GRAVITY
    return g, w, mu


def clarabel_residual(g, w, mu):
    """min t s.t. (t, w - G f) in SOC(7), (mu f1, f2, f3) in SOC(3): our own formulation."""
    n = g.shape[1] // 3
    nf = 3 * n
    scale, wn = np.abs(g).max(), np.linalg.norm(w)
    a_top = np.zeros((7, nf + 1))
    a_top[0, nf] = -1.0
    a_top[1:, :nf] = g / scale
    a_cone = np.zeros((nf, nf + 1))
    for i in range(n):
        a_cone[3 * i, 3 * i] = -mu
        a_cone[3 * i + 1, 3 * i + 1] = -1.0
        a_cone[3 * i + 2, 3 * i + 2] = -1.0
    a = sp.csc_matrix(np.vstack([a_top, a_cone]))
    b = np.concatenate([[0.0], w / wn, np.zeros(nf)])
    q = np.zeros(nf + 1)
    q[nf] = 1.0
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = 1e-10
    cones = [clarabel.SecondOrderConeT(7)] + [clarabel.SecondOrderConeT(3)] * n
    sol = clarabel.DefaultSolver(sp.csc_matrix((nf + 1, nf + 1)), q, a, b, cones, settings).solve()
    assert str(sol.status) in ("Solved", "AlmostSolved"), sol.status
    f = np.asarray(sol.x[:nf]) * wn / scale
    return np.linalg.norm(w - g @ f)


def in_cones(forces, mu):
    tangential = np.hypot(forces[:, 1], forces[:, 2])
    return bool(np.all(forces[:, 0] >= 0) and np.all(tangential <= mu * forces[:, 0] * (1 + 1e-12)))


@pytest.mark.parametrize("method", ["algorithm1", "clarabel"])
def test_residuals_match_clarabel_python(method):
    rng = np.random.default_rng(7)
    worst = 0.0
    for index in range(300):
        g, w, mu = problem(rng, index)
        res = contact_forces(g, w, mu, method=method)
        reference = clarabel_residual(g, w, mu)
        worst = max(worst, abs(res.residual - reference) / np.linalg.norm(w))
        assert res.forces.shape == (g.shape[1] // 3, 3)
        np.testing.assert_allclose(res.wrench, g @ res.forces.ravel(), rtol=0, atol=1e-9 * np.linalg.norm(w))
        assert res.residual == pytest.approx(np.linalg.norm(w - res.wrench), rel=1e-12, abs=1e-12)
        if method == "algorithm1":
            assert in_cones(res.forces, mu)
        assert res.solve_time > 0 and res.iterations >= 1
    assert worst < 1e-6, worst


@pytest.mark.parametrize("minimize", ["sum", "max"])
@pytest.mark.parametrize("norm", ["normal", "magnitude"])
def test_minimum_force_methods_agree(minimize, norm):
    rng = np.random.default_rng(11)
    for index in range(40):
        g, w, mu = problem(rng, 4 * index)  # reachable targets
        fast = contact_forces(g, w, mu, minimize=minimize, norm=norm)
        ref = contact_forces(g, w, mu, method="clarabel", minimize=minimize, norm=norm)
        per = fast.forces[:, 0] if norm == "normal" else np.linalg.norm(fast.forces, axis=1)
        per_ref = ref.forces[:, 0] if norm == "normal" else np.linalg.norm(ref.forces, axis=1)
        total = np.sum if minimize == "sum" else np.max
        assert total(per) == pytest.approx(total(per_ref), rel=1e-4)
        # Minimizing never gives more than the plain solution, and the wrench is unchanged.
        plain = contact_forces(g, w, mu, norm=norm)
        per_plain = plain.forces[:, 0] if norm == "normal" else np.linalg.norm(plain.forces, axis=1)
        assert total(per) <= total(per_plain) * (1 + 1e-5)
        np.testing.assert_allclose(fast.wrench, plain.wrench, atol=1e-7 * np.linalg.norm(w))


def test_per_contact_mu_and_list_inputs():
    rng = np.random.default_rng(3)
    g = foot_soles(rng, 2)
    mu = np.linspace(0.3, 1.0, 8)
    f = np.tile([MASS * GRAVITY / 8, 0.0, 0.0], 8)
    w = list(g @ f)
    res = contact_forces(g.tolist(), w, mu)
    assert in_cones(res.forces, mu)
    assert res.residual < 1e-6
    assert "ContactForces(n_contacts=8" in repr(res)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"G": np.zeros((5, 6))}, "G must have shape"),
        ({"G": np.zeros((6, 7))}, "G must have shape"),
        ({"G": np.zeros(18)}, "G must have shape"),
        ({"w": np.zeros(5)}, r"w must have shape \(6,\)"),
        ({"w": np.array([0, 0, np.nan, 0, 0, 0])}, "w"),
        ({"mu": 0.0}, "mu"),
        ({"mu": -1.0}, "mu"),
        ({"mu": float("inf")}, "mu"),
        ({"mu": np.ones(3)}, "mu"),
        ({"method": "slsqp"}, "method"),
        ({"minimize": "min"}, "minimize"),
        ({"norm": "l1"}, "norm"),
    ],
)
def test_bad_inputs_raise_value_error(kwargs, match):
    rng = np.random.default_rng(0)
    args = {"G": foot_soles(rng, 1), "w": np.array([0, 0, 600.0, 0, 0, 0]), "mu": 0.5}
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        contact_forces(**args)


def test_non_finite_g_raises_value_error():
    rng = np.random.default_rng(1)
    g = foot_soles(rng, 1)
    g[3, 4] = np.inf
    with pytest.raises(ValueError, match="G"):
        contact_forces(g, np.zeros(6), 0.5)
