"""Generalized-α for constrained mechanical systems (Chung & Hulbert, J. Appl. Mech. 60,
1993; index-3 form of Arnold & Brüls, Multibody Syst. Dyn. 18, 2007), Newton on a sparse
tangent.

The system M q̈ + Φ_qᵀ λ = Q(q, q̇, t), Φ(q, t) = 0 (M constant) is advanced with the
pseudo-acceleration a:

    (1 − α_m) a_{n+1} + α_m a_n = (1 − α_f) q̈_{n+1} + α_f q̈_n,
    q_{n+1} = q_n + h q̇_n + h² (½ − β) a_n + h² β a_{n+1},
    q̇_{n+1} = q̇_n + h (1 − γ) a_n + h γ a_{n+1},

and the equations of motion and the position constraints hold at t_{n+1}. The unknowns are
q_{n+1}, λ_{n+1}; ∂q̇/∂q = γ' = γ/(hβ), ∂q̈/∂q = β' = (1 − α_m)/(h² β (1 − α_f)). Newton's
matrix [[β'M + γ'C_t + K_t + Σλ Φ_qq, Φ_qᵀ], [Φ_q, 0]] with K_t = −∂Q/∂q, C_t = −∂Q/∂q̇,
factorised sparse (SuperLU). The integrator knows no beam: any object with the methods of
:class:`System` will do.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Protocol

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

__all__ = ["System", "Parameters", "State", "NewtonError", "initial_state", "step", "advance"]


class System(Protocol):
    """What the integrator needs of a constrained system."""

    n_q: int
    M: sp.spmatrix

    def generalized_force(self, q: np.ndarray, qd: np.ndarray, t: float) -> np.ndarray:
        """Q(q, q̇, t)."""

    def newton_system(
        self, q: np.ndarray, qd: np.ndarray, lam: np.ndarray, t: float, bp: float, gp: float
    ) -> tuple[np.ndarray, sp.spmatrix, sp.spmatrix]:
        """Q, Φ_q and [[bp M + gp C_t + K_t + Σλ Φ_qq, Φ_qᵀ], [Φ_q, 0]] (CSC)."""

    def constraints(self, q: np.ndarray, t: float) -> np.ndarray:
        """Φ(q, t)."""

    def constraint_jacobian(self, q: np.ndarray) -> sp.spmatrix:
        """Φ_q."""

    def constraint_acceleration_rhs(self, q: np.ndarray, qd: np.ndarray, t: float) -> np.ndarray:
        """γ with Φ_q q̈ = γ."""


@dataclass(frozen=True, kw_only=True)
class Parameters:
    """Integrator settings."""

    #: spectral radius at infinity ρ∞ ∈ [0, 1] (1: no numerical dissipation)
    rho_infinity: float = 0.9
    #: Newton stops when max |Δq| ≤ tolerance · position_scale
    tolerance: float = 1e-9
    #: length scale of the coordinates, m
    position_scale: float = 1.0
    #: Newton iteration limit per step
    max_iterations: int = 30

    @property
    def alpha_m(self) -> float:
        return (2.0 * self.rho_infinity - 1.0) / (self.rho_infinity + 1.0)

    @property
    def alpha_f(self) -> float:
        return self.rho_infinity / (self.rho_infinity + 1.0)

    @property
    def gamma(self) -> float:
        return 0.5 - self.alpha_m + self.alpha_f

    @property
    def beta(self) -> float:
        return 0.25 * (self.gamma + 0.5) ** 2


@dataclass(frozen=True)
class State:
    """The integrator's state at time t."""

    t: float
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    #: pseudo-acceleration a
    a: np.ndarray
    #: Lagrange multipliers λ
    lam: np.ndarray


class NewtonError(RuntimeError):
    """Newton's method did not converge; ``t`` is the time of the attempted step."""

    def __init__(self, t: float, message: str) -> None:
        super().__init__(message)
        self.t = t


def initial_state(system: System, q: np.ndarray, qd: np.ndarray, t: float) -> State:
    """Consistent accelerations and multipliers at t: [[M, Φ_qᵀ], [Φ_q, 0]] [q̈; λ] = [Q; γ]."""
    Q = system.generalized_force(q, qd, t)
    J = system.constraint_jacobian(q)
    A = sp.bmat([[system.M, J.T], [J, None]], format="csc")
    sol = spla.spsolve(A, np.concatenate([Q, system.constraint_acceleration_rhs(q, qd, t)]))
    qdd = sol[: system.n_q]
    return State(t=t, q=q.copy(), qd=qd.copy(), qdd=qdd, a=qdd.copy(), lam=sol[system.n_q :])


def step(system: System, s: State, h: float, p: Parameters) -> tuple[State, int]:
    """One step of size h; returns the new state and the Newton iterations used.

    Raises
    ------
    NewtonError if Newton does not converge in ``p.max_iterations`` or produces NaN.
    """
    am, af, gamma, beta = p.alpha_m, p.alpha_f, p.gamma, p.beta
    t = s.t + h
    base = s.q + h * s.qd + h * h * (0.5 - beta) * s.a
    bp = (1.0 - am) / (h * h * beta * (1.0 - af))
    gp = gamma / (h * beta)
    q = base + h * h * beta * s.a
    lam = s.lam.copy()
    n = system.n_q
    for it in range(1, p.max_iterations + 1):
        a = (q - base) / (h * h * beta)
        qd = s.qd + h * (1.0 - gamma) * s.a + h * gamma * a
        qdd = ((1.0 - am) * a + am * s.a - af * s.qdd) / (1.0 - af)
        Q, J, A = system.newton_system(q, qd, lam, t, bp, gp)
        r = system.M @ qdd + J.T @ lam - Q
        dx = spla.splu(A).solve(-np.concatenate([r, system.constraints(q, t)]))
        if not np.all(np.isfinite(dx)):
            raise NewtonError(t, f"Newton produced non-finite values at t = {t:.6g} s")
        q = q + dx[:n]
        lam = lam + dx[n:]
        if np.max(np.abs(dx[:n])) <= p.tolerance * p.position_scale:
            a = (q - base) / (h * h * beta)
            qd = s.qd + h * (1.0 - gamma) * s.a + h * gamma * a
            qdd = ((1.0 - am) * a + am * s.a - af * s.qdd) / (1.0 - af)
            return State(t=t, q=q, qd=qd, qdd=qdd, a=a, lam=lam), it
    raise NewtonError(
        t, f"Newton did not converge in {p.max_iterations} iterations at t = {t:.6g} s"
    )


def advance(
    system: System, s: State, h: float, p: Parameters, *, max_halvings: int
) -> tuple[list[State], int, int]:
    """Advance by h, halving the step (recursively, up to ``max_halvings`` levels) where
    Newton fails. Returns the states reached (the last at s.t + h), the iterations and the
    halvings used.

    Raises
    ------
    NewtonError when even the smallest allowed step fails.
    """
    try:
        new, its = step(system, s, h, p)
        return [new], its, 0
    except NewtonError:
        if max_halvings == 0:
            raise
    first, its1, hv1 = advance(system, s, h / 2, p, max_halvings=max_halvings - 1)
    second, its2, hv2 = advance(system, first[-1], h / 2, p, max_halvings=max_halvings - 1)
    end = replace(second[-1], t=s.t + h)
    return first + second[:-1] + [end], its1 + its2, 1 + hv1 + hv2
