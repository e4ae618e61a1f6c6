"""The ANCF chain's Newton iteration compiled by Numba (LLVM): the residual
[M q̈ + Φ_qᵀ λ − Q_e − Q_d; Φ] (the algebra of :meth:`reference.ancf.Element.state` and
:meth:`reference.tether.Beam.constraints`), Newton's matrix straight into band storage (that
of :meth:`reference.tether.Beam.newton_system`), the band LU's substitutions with the turn of
:class:`reference.tether.CorotatedLU`, and the correction −A⁻¹ r in one call.

The element force loops over elements and Gauss points with the nonzero rows of each slot
matrix C_p (4 or 6 of 8, each with 4 or fewer entries): A_p e = (C_p ⊗ I₃) e,
m_p = ½ eᵀ A_p e, and Q = −Σ_p W_p (m_p − m_p⁰ + β ṁ_p) A_p e. In NumPy the same residual is
some 35 array operations of a microsecond each on vectors of a few hundred entries; compiled
it is one call (``cache=True``: compiled once per machine, then loaded from ``__pycache__``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = [
    "newton_band",
    "newton_correction",
    "newton_residual",
    "sparse_forms",
    "turned_band_solve",
]


def sparse_forms(C: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The slot matrices C (P, 8, 8) by their nonzero rows: the rows of point p are
    pointer[p] … pointer[p + 1] − 1, row r is slot ``slot[r]`` with the entries ``value[r]``
    in the slots ``column[r]`` (padded with zeros to the longest row, so that every row's
    loop has one length: a zero entry adds an exact 0)."""
    points, a, b = np.nonzero(C)
    keys, starts, counts = np.unique(points * 8 + a, return_index=True, return_counts=True)
    width = int(counts.max())
    column = np.zeros((keys.size, width), dtype=np.int64)
    value = np.zeros((keys.size, width))
    for r, (start, count) in enumerate(zip(starts, counts, strict=True)):
        entries = slice(start, start + count)
        column[r, :count], value[r, :count] = b[entries], C[points[entries], a[entries], b[entries]]
    pointer = np.searchsorted(keys // 8, np.arange(C.shape[0] + 1))
    return pointer, keys % 8, column, value


@njit(cache=True)
def newton_residual(
    q, qd, qdd, lam, g, beta, n_el, pointer, slot, column, value, weight, s0,
    m_pointer, m_index, m_value, driven, ia, ib, f, c0, out,
):  # fmt: skip
    """Write [M q̈ + Φ_qᵀ λ − Q_e − Q_d; Φ] into ``out`` (n_q + n_c).

    M in CSR (m_pointer, m_index, m_value); the element's slot matrices as from
    :func:`sparse_forms` with ``weight`` = W_p and ``s0`` the stress-free measures (n_el, P);
    the drive's coordinates ``driven`` with their prescribed values g; the bilinear
    constraints f a·b − c0 on the index triples ``ia``, ``ib``; β the Kelvin–Voigt time, s.
    """
    n_q = q.size
    for i in range(n_q):
        acc = 0.0
        for k in range(m_pointer[i], m_pointer[i + 1]):
            acc += m_value[k] * qdd[m_index[k]]
        out[i] = acc
    G = np.empty((column.shape[0], 3))
    F = np.empty(24)
    for e in range(n_el):
        # the element's vector and rate (slot a, component j at 3a + j), as contiguous slices
        x, v = q[12 * e : 12 * e + 24], qd[12 * e : 12 * e + 24]
        F[:] = 0.0
        for p in range(weight.size):
            # A_p e on the slots it reaches (G, row by row) and m_p = ½ e·A_p e
            m = 0.0
            for r in range(pointer[p], pointer[p + 1]):
                g0 = g1 = g2 = 0.0
                for t in range(column.shape[1]):
                    b, c = 3 * column[r, t], value[r, t]
                    g0 += c * x[b]
                    g1 += c * x[b + 1]
                    g2 += c * x[b + 2]
                G[r, 0], G[r, 1], G[r, 2] = g0, g1, g2
                i = 3 * slot[r]
                m += x[i] * g0
                m += x[i + 1] * g1
                m += x[i + 2] * g2
            rate = 0.0
            if beta > 0.0:
                for r in range(pointer[p], pointer[p + 1]):
                    i = 3 * slot[r]
                    rate += v[i] * G[r, 0]
                    rate += v[i + 1] * G[r, 1]
                    rate += v[i + 2] * G[r, 2]
            w = weight[p] * (0.5 * m - s0[e, p] + beta * rate)
            for r in range(pointer[p], pointer[p + 1]):
                i = 3 * slot[r]
                F[i] += w * G[r, 0]
                F[i + 1] += w * G[r, 1]
                F[i + 2] += w * G[r, 2]
        y = out[12 * e : 12 * e + 24]
        for i in range(24):
            y[i] += F[i]
    nd = driven.size
    for i in range(nd):
        out[driven[i]] += lam[i]
        out[n_q + i] = q[driven[i]] - g[i]
    for k in range(f.size):
        w = f[k] * lam[nd + k]
        dot = 0.0
        for j in range(3):
            out[ia[k, j]] += w * q[ib[k, j]]
            out[ib[k, j]] += w * q[ia[k, j]]
            dot += q[ia[k, j]] * q[ib[k, j]]
        out[n_q + nd + k] = f[k] * dot - c0[k]


@njit(cache=True, error_model="numpy")
def _band_substitute(lu, pivots, kl, ku, b):
    """Overwrite b with the solution of A x = b, A = P L U factorised by LAPACK dgbtrf into
    the band storage ``lu`` (0-based ``pivots``): the row interchanges and L's multipliers
    column by column, then U (upper bandwidth kl + ku) backwards, as dgbtrs and dtbsv do
    (the inner loops over contiguous slices, which LLVM vectorises)."""
    n = b.size
    kd = kl + ku
    for j in range(n - 1):
        l = pivots[j]
        if l != j:
            b[l], b[j] = b[j], b[l]
        bj = b[j]
        m = min(kl, n - 1 - j)
        below, column = b[j + 1 : j + 1 + m], lu[kd + 1 : kd + 1 + m, j]
        for i in range(m):
            below[i] -= bj * column[i]
    for j in range(n - 1, -1, -1):
        bj = b[j] / lu[kd, j]
        b[j] = bj
        top = max(0, j - kd)
        above, column = b[top:j], lu[kd + top - j : kd, j]
        for i in range(j - top):
            above[i] -= bj * column[i]


@njit(cache=True)
def turned_band_solve(lu, pivots, kl, ku, order, fit, slopes, basis, vectors, q, rhs, out):
    """Write into ``out`` the x with T A Tᵀ x = rhs, A factorised as in
    :func:`_band_substitute` with its unknowns permuted (position k holds unknown
    ``order[k]``), T turning the first ``vectors`` entries (3-vectors) by the rotation
    R(ψ) = cos ψ I + sin ψ [a]× + (1 − cos ψ) a aᵀ (``basis`` = I, [a]×, a aᵀ) with
    tan ψ = fit[1]·q[slopes] / fit[0]·q[slopes] (see :class:`reference.tether.CorotatedLU`)."""
    dot = 0.0
    cross = 0.0
    for k in range(slopes.size):
        dot += fit[0, k] * q[slopes[k]]
        cross += fit[1, k] * q[slopes[k]]
    psi = np.arctan2(cross, dot)
    c, s = np.cos(psi), np.sin(psi)
    R = c * basis[0] + s * basis[1] + (1.0 - c) * basis[2]
    n = rhs.size
    turned = rhs.copy()
    for v in range(0, vectors, 3):
        for j in range(3):
            turned[v + j] = rhs[v] * R[0, j] + rhs[v + 1] * R[1, j] + rhs[v + 2] * R[2, j]
    b = np.empty(n)
    for k in range(n):
        b[k] = turned[order[k]]
    _band_substitute(lu, pivots, kl, ku, b)
    for k in range(n):
        out[order[k]] = b[k]
    for v in range(0, vectors, 3):
        x0, x1, x2 = out[v], out[v + 1], out[v + 2]
        for j in range(3):
            out[v + j] = R[j, 0] * x0 + R[j, 1] * x1 + R[j, 2] * x2


@njit(cache=True)
def newton_correction(
    q, qd, qdd, lam, g, beta, n_el, pointer, slot, column, value, weight, s0,
    m_pointer, m_index, m_value, driven, ia, ib, f, c0, external,
    lu, pivots, kl, ku, order, fit, slopes, basis, vectors, r, dx,
):  # fmt: skip
    """Write into ``dx`` Newton's correction −A⁻¹ r: r the residual of
    :func:`newton_residual` less the ``external`` force (n_q), solved as in
    :func:`turned_band_solve`; ``r`` is scratch (n_q + n_c)."""
    newton_residual(
        q, qd, qdd, lam, g, beta, n_el, pointer, slot, column, value, weight, s0,
        m_pointer, m_index, m_value, driven, ia, ib, f, c0, r,
    )  # fmt: skip
    for i in range(r.size):
        r[i] = -(r[i] - external[i]) if i < external.size else -r[i]
    turned_band_solve(lu, pivots, kl, ku, order, fit, slopes, basis, vectors, q, r, dx)


@njit(cache=True)
def newton_band(
    q, qd, lam, bp, gp, beta, n_el, pointer, slot, column, value, weight, s0,
    m_value, m_at, block_at, hessian_f, hessian_at, driven, ia, ib, f, jacobian_at,
    transpose_at, band,
):  # fmt: skip
    """Add Newton's matrix [[bp M + gp C_t + K_t + Σλ Φ_qq, Φ_qᵀ], [Φ_q, 0]] into the flat
    band storage ``band`` at the positions ``*_at`` of its entries (as
    :class:`reference.band.BandPattern` places them): the mass entries ``m_value``; per
    element K_e + gp C_e with K_e = Σ_p W_p [g gᵀ + s A_p + β (g ġᵀ + ṡ A_p)] and
    C_e = β Σ_p W_p g gᵀ (g = A_p e, s = m_p − m_p⁰, ṡ = g·ė: the algebra of
    :meth:`reference.ancf.Element.stiffness` and :meth:`~reference.ancf.Element.damping`,
    24 × 24 row-major per element); the constraint Hessian f λ (``hessian_f`` per entry,
    the multiplier of entry k is the bilinear constraint k div 3 of each half); Φ_q's
    entries (the drive's ones, then f q[ib], f q[ia]) at ``jacobian_at`` and
    ``transpose_at``."""
    for k in range(m_value.size):
        band[m_at[k]] += bp * m_value[k]
    P = weight.size
    g = np.zeros((P, 24))
    gd = np.zeros((P, 24))
    left = np.empty((P, 24))
    for e in range(n_el):
        base = 12 * e
        g[:, :] = 0.0
        gd[:, :] = 0.0
        for p in range(P):
            for r in range(pointer[p], pointer[p + 1]):
                a = slot[r]
                for t in range(column.shape[1]):
                    b, c = column[r, t], value[r, t]
                    for j in range(3):
                        g[p, 3 * a + j] += c * q[base + 3 * b + j]
                        gd[p, 3 * a + j] += c * qd[base + 3 * b + j]
        # the outer products Σ_p W_p [(1 + β gp) g gᵀ + β g ġᵀ] as matrix products
        for p in range(P):
            for i in range(24):
                left[p, i] = weight[p] * (1.0 + beta * gp) * g[p, i]
        K = np.dot(left.T, g)
        if beta > 0.0:
            for p in range(P):
                for i in range(24):
                    left[p, i] = weight[p] * beta * g[p, i]
            K += np.dot(left.T, gd)
        # the forms' part W_p (s + β ṡ) A_p, A_p = C_p ⊗ I₃
        for p in range(P):
            m = 0.0
            rate = 0.0
            for i in range(24):
                m += q[base + i] * g[p, i]
                rate += qd[base + i] * g[p, i]
            wf = weight[p] * (0.5 * m - s0[e, p] + beta * rate)
            for r in range(pointer[p], pointer[p + 1]):
                a = slot[r]
                for t in range(column.shape[1]):
                    b, c = column[r, t], value[r, t]
                    for j in range(3):
                        K[3 * a + j, 3 * b + j] += wf * c
        at = block_at[e]
        for i in range(24):
            for j in range(24):
                band[at[24 * i + j]] += K[i, j]
    n_h = hessian_f.size // 2
    nd = driven.size
    for k in range(hessian_f.size):
        band[hessian_at[k]] += hessian_f[k] * lam[nd + (k % n_h) // 3]
    for i in range(nd):
        band[jacobian_at[i]] += 1.0
        band[transpose_at[i]] += 1.0
    n_b = f.size * 3
    for k in range(f.size):
        for j in range(3):
            x = f[k] * q[ib[k, j]]
            y = f[k] * q[ia[k, j]]
            band[jacobian_at[nd + 3 * k + j]] += x
            band[transpose_at[nd + 3 * k + j]] += x
            band[jacobian_at[nd + n_b + 3 * k + j]] += y
            band[transpose_at[nd + n_b + 3 * k + j]] += y
