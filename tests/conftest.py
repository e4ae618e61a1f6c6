"""Test-wide settings: strict floating point and deterministic hypothesis profiles."""

import os

# Small dense eigenproblems and factorisations are many times slower with threaded BLAS on this
# shared 2-core machine; tests run single-threaded (set before NumPy loads BLAS).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from hypothesis import HealthCheck, settings  # noqa: E402

# Numerics strict in tests (diffrax's habit): a NaN or an overflow is an error, not a value.
# Underflow stays silent: it is benign in exponentials and products of small numbers.
np.seterr(divide="raise", invalid="raise", over="raise", under="ignore")

# Deterministic by default (CI and local): the same examples every run.
settings.register_profile(
    "default",
    derandomize=True,
    deadline=None,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow],
)
# Randomised exploration on demand: HYPOTHESIS_PROFILE=explore pytest ...
settings.register_profile("explore", deadline=None, max_examples=200)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))
