"""Linear control design: CARE/LQR, the matrix exponential, ZOH discretization, the dual-LQR
(steady-state Kalman) observer gain, and the observer-based LQR balance loop of Zheng Ch. 2.

All work is done in Rust (``geta._native``); these wrappers convert to float64 numpy arrays and
name the offending argument in every ``ValueError``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from geta import _native
from geta._native import LqrBalance
from geta.contact import ContactForces, contact_forces

__all__ = [
    "ContactForces",
    "LQRResult",
    "LqrBalance",
    "contact_forces",
    "discretize_zoh",
    "expm",
    "kalman_gain",
    "lqr",
    "solve_care",
]


class LQRResult(NamedTuple):
    """Result of :func:`lqr`; unpacks as ``K, P, eigs = lqr(A, B, Q, R)``.

    K: gain (m, n), u = -K x.  P: stabilizing CARE solution (n, n).
    closed_loop_eigenvalues: eig(A - B K), complex (n,), sorted by real then imaginary part.
    """

    K: np.ndarray
    P: np.ndarray
    closed_loop_eigenvalues: np.ndarray


def _matrix(name: str, value) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a real 2-D array: {exc}") from None
    if arr.ndim != 2:
        raise ValueError(f"{name} must be a 2-D array, got shape {arr.shape}")
    return arr


def lqr(A, B, Q, R) -> LQRResult:
    """Continuous LQR for dx/dt = A x + B u with cost ∫ xᵀQx + uᵀRu dt.

    Requires Q symmetric PSD, R symmetric PD and (A, B) stabilizable; matches
    ``scipy.linalg.solve_continuous_are`` to ~1e-10 relative.
    """
    k, p, eigs = _native.lqr(_matrix("A", A), _matrix("B", B), _matrix("Q", Q), _matrix("R", R))
    return LQRResult(k, p, eigs)


def solve_care(A, B, Q, R) -> np.ndarray:
    """Stabilizing solution P of AᵀP + PA − PBR⁻¹BᵀP + Q = 0 (same argument order as scipy)."""
    return _native.solve_care(_matrix("A", A), _matrix("B", B), _matrix("Q", Q), _matrix("R", R))


def expm(A) -> np.ndarray:
    """Matrix exponential by Padé approximation with scaling and squaring (Higham 2005)."""
    return _native.expm(_matrix("A", A))


def discretize_zoh(A, B, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(Φ, Γ) with [[Φ, Γ], [0, I]] = expm([[A, B], [0, 0]] dt): exact for inputs held over dt."""
    return _native.discretize_zoh(_matrix("A", A), _matrix("B", B), float(dt))


def kalman_gain(A, C, Q_o, R_o) -> np.ndarray:
    """Observer gain F = P_o Cᵀ R_o⁻¹ with P_o = CARE(Aᵀ, Cᵀ, Q_o, R_o): eig(A − F C) is stable."""
    return _native.kalman_gain(_matrix("A", A), _matrix("C", C), _matrix("Q_o", Q_o), _matrix("R_o", R_o))
