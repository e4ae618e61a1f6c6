"""Generalized-α for constrained mechanical systems (Chung & Hulbert, J. Appl. Mech. 60,
1993; index-3 form of Arnold & Brüls, Multibody Syst. Dyn. 18, 2007), Newton on a band
tangent kept across steps while it contracts.

The system M q̈ + Φ_qᵀ λ = Q(q, q̇, t), Φ(q, t) = 0 (M constant) is advanced with the
pseudo-acceleration a:

    (1 − α_m) a_{n+1} + α_m a_n = (1 − α_f) q̈_{n+1} + α_f q̈_n,
    q_{n+1} = q_n + h q̇_n + h² (½ − β) a_n + h² β a_{n+1},
    q̇_{n+1} = q̇_n + h (1 − γ) a_n + h γ a_{n+1},

and the equations of motion and the position constraints hold at t_{n+1}. The unknowns are
q_{n+1}, λ_{n+1}; ∂q̇/∂q = γ' = γ/(hβ), ∂q̈/∂q = β' = (1 − α_m)/(h² β (1 − α_f)). Newton's
matrix [[β'M + γ'C_t + K_t + Σλ Φ_qq, Φ_qᵀ], [Φ_q, 0]] with K_t = −∂Q/∂q, C_t = −∂Q/∂q̇.

Modified Newton (Deuflhard, Newton Methods for Nonlinear Problems, Springer 2004, §2.1.4;
Hairer & Wanner, Solving ODEs II, §IV.8): the factorised matrix of an earlier iterate, often
of an earlier step, is reused while the iteration contracts, θ_k = ‖Δq_k‖/‖Δq_{k−1}‖ ≤
``Parameters.contraction``; a matrix of an earlier step that does not is dropped and the
step restarted from the predictor (:func:`step`). The converged q_{n+1} solves the same
equations as with a fresh matrix in every iteration: the matrix only changes the path, the
stopping test bounds what is left of the error (θ/(1 − θ)‖Δq‖ for a contracting iteration).
The integrator knows no beam: any object with the methods of :class:`System` will do.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cached_property
from typing import Protocol

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numba import njit

__all__ = [
    "System",
    "Factorisation",
    "Parameters",
    "State",
    "NewtonMatrix",
    "NewtonError",
    "initial_state",
    "predict",
    "step",
    "advance",
]


class Factorisation(Protocol):
    """A factorised Newton matrix."""

    def solve(self, rhs: np.ndarray, q: np.ndarray) -> np.ndarray:
        """x with A x = rhs at the iterate q (a system with a symmetry may map the matrix
        factorised at an earlier iterate to q, e.g. turn it with the rotating tether)."""


class System(Protocol):
    """What the integrator needs of a constrained system."""

    n_q: int
    M: sp.spmatrix

    def generalized_force(self, q: np.ndarray, qd: np.ndarray, t: float) -> np.ndarray:
        """Q(q, q̇, t)."""

    def newton_correction(
        self,
        q: np.ndarray,
        qd: np.ndarray,
        qdd: np.ndarray,
        lam: np.ndarray,
        t: float,
        factor: Factorisation,
    ) -> np.ndarray:
        """Newton's correction of [q; λ], ``factor.solve(−r, q)`` with the residual
        r = [M q̈ + Φ_qᵀ λ − Q(q, q̇, t); Φ(q, t)]."""

    def newton_factor(
        self, q: np.ndarray, qd: np.ndarray, lam: np.ndarray, t: float, bp: float, gp: float
    ) -> Factorisation:
        """The factorised [[bp M + gp C_t + K_t + Σλ Φ_qq, Φ_qᵀ], [Φ_q, 0]]."""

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
    #: largest contraction θ = ‖Δq_k‖/‖Δq_{k−1}‖ accepted before the Newton matrix is
    #: refactorised at the current iterate or, kept from an earlier step, dropped for a
    #: restart from the predictor
    contraction: float = 0.05

    @cached_property
    def alpha_m(self) -> float:
        return (2.0 * self.rho_infinity - 1.0) / (self.rho_infinity + 1.0)

    @cached_property
    def alpha_f(self) -> float:
        return self.rho_infinity / (self.rho_infinity + 1.0)

    @cached_property
    def gamma(self) -> float:
        return 0.5 - self.alpha_m + self.alpha_f

    @cached_property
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
    #: (t, a, λ) of up to two earlier steps, the latest first (the predictor's history)
    past: tuple[tuple[float, np.ndarray, np.ndarray], ...] = ()


def predict(s: State, t: float) -> tuple[np.ndarray, np.ndarray]:
    """Predicted a and λ at t: the polynomial through the current and the (up to two)
    earlier steps' values (Lagrange), quadratic once two are known. a is smooth in time (q̈
    at a shifted time, Arnold & Brüls 2007), so the predictor's error in q = base + h²β a
    falls from O(h³) (constant a) to O(h⁵); it changes the iterations, not the solution."""
    points = [(s.t, s.a, s.lam), *s.past]
    weights = [
        math.prod((t - tj) / (ti - tj) for j, (tj, _, _) in enumerate(points) if j != i)
        for i, (ti, _, _) in enumerate(points)
    ]
    a, lam = weights[0] * s.a, weights[0] * s.lam
    for weight, (_, ai, li) in zip(weights[1:], points[1:], strict=True):
        a += weight * ai
        lam += weight * li
    return a, lam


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


class NewtonMatrix:
    """The factorised Newton matrix kept across iterations and steps (modified Newton), with
    the (β', γ') it was built for; ``factorisations`` counts the refactorisations."""

    def __init__(self) -> None:
        self.factor: Factorisation | None = None
        self.coefficients = (math.nan, math.nan)
        self.factorisations = 0

    def refresh(
        self,
        system: System,
        q: np.ndarray,
        qd: np.ndarray,
        lam: np.ndarray,
        t: float,
        bp: float,
        gp: float,
    ) -> None:
        """Factorise the Newton matrix at the iterate (q, q̇, λ)."""
        self.factor = system.newton_factor(q, qd, lam, t, bp, gp)
        self.coefficients = (bp, gp)
        self.factorisations += 1


@njit(cache=True)
def _kinematics(q, base, qd_0, qdd_0, h2_beta, h_gamma, c, a, qd, qdd):
    """Write a = (q − base)/(h²β), q̇ = qd_0 + hγ a, q̈ = qdd_0 + c a into a, qd, qdd."""
    for i in range(q.size):
        a[i] = (q[i] - base[i]) / h2_beta
        qd[i] = qd_0[i] + h_gamma * a[i]
        qdd[i] = qdd_0[i] + c * a[i]


@njit(cache=True)
def _size(dx, n):
    """max |dx[:n]| (NaN if one is) and whether dx·dx is finite."""
    largest, total = 0.0, 0.0
    for i in range(dx.size):
        total += dx[i] * dx[i]
        x = abs(dx[i])
        if i < n and (x > largest or x != x):
            largest = x
    return largest, math.isfinite(total)


class _RejectedError(Exception):
    """The kept matrix contracted too slowly: the step restarts from the predictor; args[0]
    is the iterations spent."""


def _converged(norm: float, theta: float, tolerance: float) -> bool:
    """Whether the correction ‖Δq_k‖ = norm and the remaining error θ/(1 − θ)‖Δq_k‖
    estimated from the contraction θ are both within the tolerance."""
    return norm <= tolerance and theta < 1.0 and norm * theta <= tolerance * (1.0 - theta)


def step(
    system: System, s: State, h: float, p: Parameters, newton: NewtonMatrix | None = None
) -> tuple[State, int]:
    """One step of size h; returns the new state and the Newton iterations used.

    ``newton`` carries the factorised Newton matrix from step to step. Newton stops when the
    correction ‖Δq‖ and the estimated remaining error θ/(1 − θ)‖Δq‖ are both within
    ``p.tolerance · p.position_scale`` (θ = 0 with a matrix factorised at this iterate, as in
    full Newton; an old matrix's θ is measured, so it needs two corrections).

    A matrix kept from an earlier step (built for this h) is tried first, from the predictor.
    It is rejected, and the step restarted from the predictor with a matrix factorised there,
    as soon as a correction short of the tolerance shrinks by less than ``p.contraction`` (or
    is not finite, or the iterations run out). An accepted iteration thus contracted by
    θ_k ≤ ``p.contraction`` until it met the tolerance: θ_k = ‖(I − A₀⁻¹ Ā_k) Δq_{k−1}‖/‖Δq_{k−1}‖
    with Ā_k the mean Jacobian along the previous correction, so the kept matrix A₀ stood
    for the Jacobian along the whole path from the predictor, the path of Newton from the
    predictor. Refactorising at the iterate reached instead, after a poor first correction,
    let large undamped steps (Δt = 0.2 s, ρ∞ = 1) converge to another root of the step's
    equations, the energy balance 2.3 J off (tests/reference/test_ancf_newton.py). The
    restarted iteration is full Newton's first step, then the same matrix while each
    correction shrinks by ``p.contraction`` or more, refactorised at the iterate otherwise.

    A kept matrix stops only when the estimated remaining error θ/(1 − θ)‖Δq‖ (and ‖Δq‖) is
    within ``p.contraction`` times the tolerance: it converges linearly, so the tolerance
    alone left up to the tolerance in a step (2.9e-10 m at 3e-10 m, 16 elements), where a
    fresh matrix's last correction leaves a quadratically small remainder (≤ 2e-14 m); the
    supercritical spin amplifies such differences (set30-super-n6 over 1500 s: 2.5e-9 m from
    the fresh matrices' run with the tolerance alone, 2e-10 m with this, as between the fresh
    matrices' runs at tolerances 1e-10, 1e-11 and 1e-12).

    Raises
    ------
    NewtonError if Newton does not converge in ``p.max_iterations`` or produces NaN.
    """
    newton = newton or NewtonMatrix()
    am, af = p.alpha_m, p.alpha_f
    bp = (1.0 - am) / (h * h * p.beta * (1.0 - af))
    gp = p.gamma / (h * p.beta)
    predicted = predict(s, s.t + h)
    spent = 0
    if newton.factor is not None and newton.coefficients == (bp, gp):
        try:
            return _iterate(system, s, h, p, newton, predicted, kept=True)
        except _RejectedError as rejected:
            spent = rejected.args[0]
    new, its = _iterate(system, s, h, p, newton, predicted, kept=False)
    return new, spent + its


def _iterate(
    system: System,
    s: State,
    h: float,
    p: Parameters,
    newton: NewtonMatrix,
    predicted: tuple[np.ndarray, np.ndarray],
    *,
    kept: bool,
) -> tuple[State, int]:
    """Newton from the predicted (a, λ) with the kept matrix (``kept``: raises
    _RejectedError) or with one factorised at the predictor, as :func:`step` describes."""
    am, af, gamma, beta = p.alpha_m, p.alpha_f, p.gamma, p.beta
    t = s.t + h
    bp = (1.0 - am) / (h * h * beta * (1.0 - af))
    gp = gamma / (h * beta)
    base = s.q + h * s.qd + h * h * (0.5 - beta) * s.a
    q = base + h * h * beta * predicted[0]
    lam = predicted[1].copy()
    n = system.n_q
    tol = p.tolerance * p.position_scale
    # a kept matrix converges linearly: it stops one contraction below the tolerance
    stop = p.contraction * tol if kept else tol
    fresh = not kept
    previous = math.inf
    # a, q̇, q̈ of the iterate q: a = (q − base)/(h²β), q̇ = qd_0 + hγ a, q̈ = qdd_0 + c a
    qd_0 = s.qd + h * (1.0 - gamma) * s.a
    qdd_0 = (am * s.a - af * s.qdd) / (1.0 - af)
    c = (1.0 - am) / (1.0 - af)
    a, qd, qdd = np.empty(n), np.empty(n), np.empty(n)
    for it in range(1, p.max_iterations + 1):
        _kinematics(q, base, qd_0, qdd_0, h * h * beta, h * gamma, c, a, qd, qdd)
        if fresh:
            newton.refresh(system, q, qd, lam, t, bp, gp)
        dx = system.newton_correction(q, qd, qdd, lam, t, newton.factor)
        norm, finite = _size(dx, n)
        # the contraction θ: 0 for a matrix factorised at this iterate (Newton's quadratic
        # convergence), measured from the second correction on, unknown (∞) before
        theta = 0.0 if fresh else norm / previous if previous < math.inf else math.inf
        slow = previous < math.inf and theta > p.contraction
        if kept and (not finite or (slow and not _converged(norm, theta, tol))):
            raise _RejectedError(it)
        if slow and not kept:
            # the matrix contracts too slowly here: refactorise at this iterate
            newton.refresh(system, q, qd, lam, t, bp, gp)
            dx = system.newton_correction(q, qd, qdd, lam, t, newton.factor)
            norm, finite = _size(dx, n)
            theta = norm / previous
        if not finite:
            raise NewtonError(t, f"Newton produced non-finite values at t = {t:.6g} s")
        fresh = False
        q += dx[:n]
        lam += dx[n:]
        if _converged(norm, theta, stop):
            _kinematics(q, base, qd_0, qdd_0, h * h * beta, h * gamma, c, a, qd, qdd)
            past = ((s.t, s.a, s.lam), *s.past[:1])
            return State(t=t, q=q, qd=qd, qdd=qdd, a=a, lam=lam, past=past), it
        previous = norm
    if kept:
        raise _RejectedError(p.max_iterations)
    raise NewtonError(
        t, f"Newton did not converge in {p.max_iterations} iterations at t = {t:.6g} s"
    )


def advance(
    system: System,
    s: State,
    h: float,
    p: Parameters,
    *,
    max_halvings: int,
    newton: NewtonMatrix | None = None,
) -> tuple[list[State], int, int]:
    """Advance by h, halving the step (recursively, up to ``max_halvings`` levels) where
    Newton fails. Returns the states reached (the last at s.t + h), the iterations and the
    halvings used. ``newton`` as in :func:`step`.

    Raises
    ------
    NewtonError when even the smallest allowed step fails.
    """
    newton = newton or NewtonMatrix()
    try:
        new, its = step(system, s, h, p, newton)
        return [new], its, 0
    except NewtonError:
        if max_halvings == 0:
            raise
    half = {"max_halvings": max_halvings - 1, "newton": newton}
    first, its1, hv1 = advance(system, s, h / 2, p, **half)
    second, its2, hv2 = advance(system, first[-1], h / 2, p, **half)
    end = replace(second[-1], t=s.t + h)
    return first + second[:-1] + [end], its1 + its2, 1 + hv1 + hv2
