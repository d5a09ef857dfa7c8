"""Step 1 of the motion tracker (Zheng, ch. 4, (4.14)): contact forces under friction cones.

``contact_forces(G, w, mu)`` returns forces f (one (normal, tangent 1, tangent 2) triplet per contact
point) with ``sqrt(f2**2 + f3**2) <= mu * f1`` that minimize ``|w - G f|``. Two solvers give the same
answer: ``"algorithm1"`` (the support-function cone walk of Zheng & Chew 2009, the default and the
fast one) and ``"clarabel"`` (the same problem as an SOCP). ``minimize="sum"`` or ``"max"`` then picks,
among the forces that produce the same wrench, those of least total (sum) or largest (max) force in
the chosen ``norm``: ``"normal"`` (f1) or ``"magnitude"`` (|f|).
"""

from __future__ import annotations

import numpy as np

from geta._native import ContactForces
from geta._native import contact_forces as _contact_forces

__all__ = ["ContactForces", "contact_forces"]


def contact_forces(
    G,
    w,
    mu,
    method: str = "algorithm1",
    minimize: str | None = None,
    norm: str = "normal",
) -> ContactForces:
    """Contact forces in the friction cones that best produce the wrench ``w``.

    Args:
        G: contact mapping, shape (6, 3N): columns 3i, 3i+1, 3i+2 map the normal and the two tangent
            components of contact point i to the wrench.
        w: target wrench, shape (6,).
        mu: friction coefficient, a number or one per contact point (shape (N,)), finite and > 0.
        method: ``"algorithm1"`` or ``"clarabel"``.
        minimize: ``None``, ``"sum"`` (least sum of force norms) or ``"max"`` (least largest norm).
        norm: ``"normal"`` or ``"magnitude"``: the force norm that ``minimize`` uses.

    Returns:
        ContactForces with ``.forces`` (N, 3), ``.wrench`` (G f), ``.residual`` (|w - G f|),
        ``.iterations`` and ``.solve_time`` (seconds, measured in Rust).

    Raises:
        ValueError: bad shapes, non-finite values, mu <= 0, or an unknown method/minimize/norm.
    """
    mu_arg = mu if isinstance(mu, (int, float)) else np.asarray(mu, dtype=np.float64)
    return _contact_forces(
        np.asarray(G, dtype=np.float64),
        np.asarray(w, dtype=np.float64),
        mu_arg,
        method=method,
        minimize=minimize,
        norm=norm,
    )
