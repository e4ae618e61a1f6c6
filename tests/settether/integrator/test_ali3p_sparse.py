"""The tangent's fixed-pattern assembly and band LU against plain sparse arithmetic."""

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse.linalg import spsolve
from scipy.spatial.transform import Rotation

from settether.integrator import (
    Ali3pOptions,
    Tangent,
    consistent_initial_state,
    effective_mass_penalty,
)
from settether.integrator.linalg import BandedLU
from settether.integrator.tangent import TangentPattern
from tests.settether.integrator.rigid_benchmarks import TopParameters, heavy_top, top_coordinates

DT = 0.01  # s


def random_csr(rng, shape, density, duplicates=True):
    """A CSR matrix with random entries; stored entries may repeat (summed by value)."""
    count = max(1, int(density * shape[0] * shape[1]))
    rows = np.sort(rng.integers(0, shape[0], count))
    cols = rng.integers(0, shape[1], count)
    if not duplicates:
        keys = np.unique(rows * shape[1] + cols)
        rows, cols = np.divmod(keys, shape[1])
    indptr = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=shape[0]))])
    return sp.csr_matrix((rng.normal(size=rows.size), cols, indptr), shape=shape)


def grouped_jacobian(rng, n_c, n):
    """Φ_q whose rows come in groups sharing their stored columns (as a model's blocks do)."""
    columns = []
    while len(columns) < n_c:
        shared = np.sort(rng.choice(n, size=rng.integers(1, n + 1), replace=False))
        columns += [shared] * min(rng.integers(1, 4), n_c - len(columns))
    indptr = np.concatenate([[0], np.cumsum([c.size for c in columns])])
    indices = np.concatenate(columns)
    return sp.csr_matrix((rng.normal(size=indices.size), indices, indptr), shape=(n_c, n))


@settings(derandomize=True, max_examples=40, deadline=None)
@given(st.integers(1, 14), st.integers(1, 8), st.booleans(), st.integers(0, 2**32 - 1))
def test_pattern_assembly_equals_sparse_arithmetic(n, n_c, per_constraint, seed):
    rng = np.random.default_rng(seed)
    terms = {name: random_csr(rng, (n, n), 0.3) for name in ("a", "b", "c")}
    Phi_q = grouped_jacobian(rng, n_c, n)
    abar = rng.uniform(0.5, 2.0, n_c) if per_constraint else 1.7
    factors = {"a": 1.0, "b": -0.3, "c": 2.5}
    pattern = TangentPattern(terms, Phi_q)
    assert pattern.matches(terms, Phi_q)
    values = pattern.values({name: (factors[name], m) for name, m in terms.items()})
    assembled = pattern.matrix(values + pattern.penalty_values(Phi_q, abar)).toarray()
    reference = sum(factors[name] * m.toarray() for name, m in terms.items())
    reference = reference + Phi_q.T.toarray() @ (np.diag(np.broadcast_to(abar, n_c)) @ Phi_q)
    assert np.allclose(assembled, reference, rtol=1e-13, atol=1e-13)


def test_pattern_notices_a_changed_pattern():
    rng = np.random.default_rng(7)
    terms = {"a": random_csr(rng, (6, 6), 0.4)}
    Phi_q = grouped_jacobian(rng, 3, 6)
    pattern = TangentPattern(terms, Phi_q)
    moved = terms["a"].copy()
    moved.indices = (moved.indices + 1) % 6
    assert not pattern.matches({"a": moved}, Phi_q)
    assert not pattern.matches({**terms, "b": terms["a"]}, Phi_q)
    assert not pattern.matches(terms, sp.csr_matrix(Phi_q.toarray() + 1.0))


@settings(derandomize=True, max_examples=40, deadline=None)
@given(st.integers(1, 40), st.integers(0, 6), st.integers(0, 6), st.integers(0, 2**32 - 1))
def test_banded_lu_solves_like_a_dense_solve(n, kl, ku, seed):
    rng = np.random.default_rng(seed)
    i, j = np.nonzero(np.ones((n, n)))
    inside = (i - j <= kl) & (j - i <= ku)
    rows, cols = i[inside], j[inside]
    data = rng.normal(size=rows.size) + 4.0 * (rows == cols)  # nonsingular (pivoting helps)
    A = sp.coo_matrix((data, (rows, cols)), shape=(n, n)).toarray()
    b = rng.normal(size=n)
    x = BandedLU(rows, cols, n).factorise(data)(b)
    assert np.allclose(A @ x, b, rtol=1e-10, atol=1e-10 * np.abs(A).max())


def test_banded_lu_of_a_singular_matrix_raises():
    rows, cols = np.array([0, 0, 1, 1]), np.array([0, 1, 0, 1])
    with pytest.raises(ArithmeticError):
        BandedLU(rows, cols, 2).factorise(np.array([1.0, 2.0, 2.0, 4.0]))


class Repatterned:
    """A system whose force Jacobians store one extra explicit zero (a new pattern)."""

    def __init__(self, system):
        self._system = system

    def __getattr__(self, name):
        return getattr(self._system, name)

    def force_jacobians(self, q, qd, t):
        n = q.size
        extra = sp.coo_matrix(([0.0], ([0], [n - 1])), shape=(n, n))
        return tuple(
            sp.coo_matrix(
                (np.append(m.data, extra.data),
                 (np.append(m.row, extra.row), np.append(m.col, extra.col))),
                shape=(n, n),
            ).tocsr()
            for m in (sp.coo_matrix(j) for j in self._system.force_jacobians(q, qd, t))
        )  # fmt: skip


def reference_tangent(system, q, qd, qdd, t, lam, alpha):
    """f_q (ali3p module docstring) by plain sparse arithmetic, α per constraint."""
    h = 0.25 * DT * DT
    dQ_dq, dQ_dqd = system.force_jacobians(q, qd, t)
    Phi_q = system.constraint_jacobian(q, t)
    A = system.mass(q) - (0.5 * DT) * dQ_dqd - h * dQ_dq + h * (Phi_q.T @ sp.diags(alpha) @ Phi_q)
    optional = (system.mass_product_jacobian(q, qdd), system.constraint_hessian_product(q, t, lam))
    for term in optional:  # an empty matrix stands for an absent term
        if term.shape == A.shape:
            A = A + h * term
    return A


def test_tangent_follows_a_changed_pattern():
    """One Tangent used with a system whose pattern changes rebuilds its pattern and still
    solves with the tangent of sparse arithmetic."""
    top = heavy_top(TopParameters())
    q0, qd0 = top_coordinates(
        Rotation.from_rotvec([0.4, 0.1, 0.0]).as_matrix(), np.array([1, 0, 9])
    )
    options = Ali3pOptions(dt=DT, alpha=effective_mass_penalty(top, q0, 0.0, DT))
    state = consistent_initial_state(top, q0, qd0, options=options)
    b = np.random.default_rng(3).normal(size=q0.size)
    tangent = Tangent()
    for system in (top, Repatterned(top), top):
        tangent.factorise(
            system, q=state.q, qd=state.qd, qdd=state.qdd, t=state.t, lam=state.lam,
            Phi_q=system.constraint_jacobian(state.q, state.t),
            dt=DT, alpha=options.alpha,
        )  # fmt: skip
        A = reference_tangent(
            system, state.q, state.qd, state.qdd, state.t, state.lam, options.alpha
        )
        assert np.allclose(tangent.solve(b), spsolve(sp.csc_matrix(A), b), rtol=1e-9, atol=0)


@pytest.mark.parametrize("wide", [False, True], ids=["tridiagonal", "scattered"])
def test_pattern_factorises_band_or_scattered_matrices(wide):
    """Band LU for a narrow band, SuperLU for entries scattered far from the diagonal."""
    n = 120  # beyond BAND_DENSE_SIZE
    rng = np.random.default_rng(11)
    scattered = random_csr(rng, (n, n), 0.01, duplicates=False) if wide else sp.csr_matrix((n, n))
    A = (sp.diags([1.0, 5.0, 1.0], [-1, 0, 1], shape=(n, n)) + scattered).tocsr()
    pattern = TangentPattern({"A": A}, sp.csr_matrix((1, n)))
    coo = A.tocoo()
    assert BandedLU.suits(coo.row, coo.col, n) is not wide
    b = rng.normal(size=n)
    x = pattern.factorise(pattern.values({"A": (1.0, A)}))(b)
    assert np.allclose(A @ x, b, rtol=1e-12, atol=1e-12)
