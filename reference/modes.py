"""Natural frequencies of the ANCF beam linearised about its stress-free, unspun state.

Generalised eigenproblem K φ = ω² M φ on the null space Z of the constraint Jacobian
(Φ_q Z = 0, constraints eliminated): (Zᵀ K Z) y = ω² (Zᵀ M Z) y, K the tangent stiffness
plus Σλ Φ_qq (λ = 0 in the unloaded state). Each mode is classified by the strain measure that
stores most of its strain energy.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from reference.ancf import MEASURES
from reference.tether import Beam

__all__ = ["KINDS", "beam_modes"]

#: mode kinds by the dominant strain measure (MEASURES order): "bending-x" is along u (X)
KINDS = dict(zip(MEASURES, ("axial", "bending-x", "bending-z", "torsion"), strict=True))


def beam_modes(beam: Beam) -> list[dict[str, object]]:
    """All modes of the linearised beam, ascending in ω: dicts with ``kind``, ``index``
    (1-based within the kind), ``omega`` (rad/s) and ``energy_fractions`` (per measure)."""
    q = beam.q_stress_free
    st = beam.element.state(q)
    Z = sla.null_space(beam.constraint_jacobian(q).toarray())
    K = Z.T @ beam.element.matrix(beam.element.stiffness(st)).toarray() @ Z
    M = Z.T @ (beam.M.toarray()) @ Z
    w2, Y = sla.eigh(K, M)
    modes: list[dict[str, object]] = []
    counts = dict.fromkeys(KINDS.values(), 0)
    for lam, y in zip(w2, Y.T, strict=True):
        energy = beam.element.energy_by_measure(st, Z @ y)
        kind = KINDS[MEASURES[int(np.argmax(energy))]]
        counts[kind] += 1
        modes.append(
            {
                "kind": kind,
                "index": counts[kind],
                "omega": float(np.sqrt(max(lam, 0.0))),
                "energy_fractions": dict(
                    zip(MEASURES, (energy / energy.sum()).tolist(), strict=True)
                ),
            }
        )
    return modes
