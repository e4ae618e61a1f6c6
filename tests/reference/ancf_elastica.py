"""The exact elastica of a cantilever under a dead tip force normal to its axis (Bisshopp &
Drucker, Q. Appl. Math. 3, 1945), by high-accuracy shooting on the exact equations.

With s ∈ [0, 1] the arc length over L, θ(s) the slope angle and α = PL²/EI:
θ'' = −α cos θ, θ(0) = 0, θ'(1) = 0 (no tip moment); x' = cos θ, y' = sin θ.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq


def _integrate(alpha: float, curvature0: float) -> np.ndarray:
    def rhs(_s: float, y: np.ndarray) -> list[float]:
        return [y[1], -alpha * np.cos(y[0]), np.cos(y[0]), np.sin(y[0])]

    sol = solve_ivp(
        rhs, (0.0, 1.0), [0.0, curvature0, 0.0, 0.0], method="DOP853", rtol=1e-12, atol=1e-13
    )
    return sol.y[:, -1]


def tip_state(alpha: float) -> np.ndarray:
    """[θ(1), θ'(1), x(1), y(1)] of the elastica for α = PL²/EI.

    The root curvature θ'(0) lies in (0, α]: θ'(0) = α·x(1) (the root moment) and x(1) ≤ 1.
    """
    c = brentq(lambda c: _integrate(alpha, c)[1], 1e-12, alpha, xtol=1e-14, rtol=1e-14)
    return _integrate(alpha, c)


def tip_displacements(alpha: float) -> tuple[float, float]:
    """(axial shortening, transverse deflection) of the tip over L for α = PL²/EI."""
    tip = tip_state(alpha)
    return 1.0 - tip[2], tip[3]
