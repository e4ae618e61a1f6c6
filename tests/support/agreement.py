"""Round-off agreement of two computations of the same array."""

import numpy as np

#: round-off agreement, relative to the expected array's largest entry
RTOL = 1e-12


def close(got, want, rtol: float = RTOL) -> None:
    """max|got − want| ≤ rtol · max|want| (the scale of the whole array, not entry by entry)."""
    scale = max(np.abs(want).max(), np.finfo(float).tiny)
    assert np.abs(got - want).max() <= rtol * scale, np.abs(got - want).max() / scale
