"""The factorised Newton tangent of the ALi3-P integrator, kept across iterations and steps."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import scipy.sparse as sp

from settether.integrator.linalg import factorise, penalty_matrix
from settether.integrator.system import ConstrainedSystem

__all__ = ["Tangent"]


def is_present(matrix: sp.spmatrix, n: int) -> bool:
    """Whether an optional tangent contribution is there ("an empty matrix" means absent)."""
    return matrix.shape == (n, n) and matrix.nnz > 0


class Tangent:
    """The factorised Newton tangent and the projection metric W, reused across steps, and
    the projections' last multipliers (their warm start at the next step).

    Mutable working storage of one run: create one per run (or per sequence of
    :func:`~.ali3p.step` calls) and pass it to every step. The factorisation is renewed when Δt
    changes or Newton slows.
    """

    __slots__ = (
        "dt",
        "solve",
        "weight",
        "factorisations",
        "_backoff",
        "_fresh_steps",
        "sigma_v",
        "sigma_a",
    )

    #: longest run of steps that start with a fresh factorisation after reuse failed
    max_backoff = 32

    def __init__(self) -> None:
        #: step size the factorisation was built for, s
        self.dt: float | None = None
        #: x ↦ f_q⁻¹ x, or None when a new factorisation is due
        self.solve: Callable[[np.ndarray], np.ndarray] | None = None
        #: W = M + (Δt/2) C_t + (Δt²/4) K_t at the factorisation's state
        self.weight: sp.spmatrix | None = None
        #: factorisations made so far
        self.factorisations = 0
        self._backoff = 1
        self._fresh_steps = 0
        #: multipliers of the last velocity and acceleration projections
        self.sigma_v: np.ndarray | None = None
        self.sigma_a: np.ndarray | None = None

    def reject_reuse(self) -> None:
        """A factorisation kept from an earlier step failed: start the next steps (1, 2, 4, …
        of them, doubling on every failure) with a fresh one."""
        self._fresh_steps = self._backoff
        self._backoff = min(2 * self._backoff, self.max_backoff)

    def accept_reuse(self) -> None:
        """A factorisation kept from an earlier step worked: keep reusing."""
        self._backoff = 1

    def skip_reuse(self) -> bool:
        """Whether this step should start with a fresh factorisation."""
        if self._fresh_steps:
            self._fresh_steps -= 1
            return True
        return False

    def invalidate(self) -> None:
        """Ask for a new factorisation at the next use."""
        self.solve = None

    def factorise(
        self,
        system: ConstrainedSystem,
        *,
        q: np.ndarray,
        qd: np.ndarray,
        qdd: np.ndarray,
        t: float,
        lam: np.ndarray,
        M: sp.spmatrix,
        Phi_q: sp.spmatrix,
        dt: float,
        alpha: float | np.ndarray,
    ) -> None:
        """Assemble and factorise f_q (:mod:`~.ali3p`) at (q, q̇, q̈, t) with multipliers λ*."""
        n = q.size
        h = 0.25 * dt * dt
        dQ_dq, dQ_dqd = system.force_jacobians(q, qd, t)
        W = M - (0.5 * dt) * dQ_dqd - h * dQ_dq
        A = W + penalty_matrix(Phi_q, h * alpha)
        dMa_dq = system.mass_product_jacobian(q, qdd)
        if is_present(dMa_dq, n):
            A = A + h * dMa_dq
        H = system.constraint_hessian_product(q, t, lam)
        if is_present(H, n):
            A = A + h * H
        self.solve = factorise(A)
        self.weight = sp.csr_matrix(W)
        self.dt = dt
        self.factorisations += 1
