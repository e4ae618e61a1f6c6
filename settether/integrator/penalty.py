"""A penalty α scaled to the constraints' effective masses (a choice, not part of the method)."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from settether.integrator.system import ConstrainedSystem

__all__ = ["effective_mass_penalty"]


def effective_mass_penalty(
    system: ConstrainedSystem, q: np.ndarray, t: float, dt: float, ratio: float = 1e3
) -> np.ndarray:
    """Per-constraint penalty α_k = ratio · (4/Δt²) · m_k, m_k = 1 / (Φ_q M⁻¹ Φ_qᵀ)_kk.

    m_k is the mass that constraint k "sees" (the inverse of its row's compliance); with this
    α the scaled penalty (Δt²/4) α_k is ``ratio`` times m_k for every constraint, so the
    multiplier iteration and the projections contract by about 1/ratio per iteration whatever
    the constraints' units, while the tangent's conditioning grows only like ``ratio``.

    Parameters
    ----------
    system, q, t
        the system and the configuration (s) at which the effective masses are taken.
    dt
        time step, s.
    ratio
        (Δt²/4) α_k / m_k, dimensionless. Larger: fewer multiplier iterations, but a
        factorisation kept from an earlier step goes stale sooner (its penalty part is off by
        about ``ratio`` times the rotation of Φ_q since).

    Raises
    ------
    ValueError
        if M(q) is singular (then choose α by hand).
    """
    Phi_q = sp.csr_matrix(system.constraint_jacobian(q, t))
    try:
        compliance = Phi_q @ splu(sp.csc_matrix(system.mass(q))).solve(Phi_q.T.toarray())
    except RuntimeError as error:
        raise ValueError(f"M(q) is singular: {error}") from error
    return ratio * (4.0 / (dt * dt)) / np.diag(compliance)
