"""Test-wide settings: strict floating point and deterministic hypothesis profiles."""

import os

import numpy as np
from hypothesis import HealthCheck, settings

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
