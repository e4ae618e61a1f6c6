"""Shared runs and references of the integrator tests."""

import sys
from pathlib import Path

# the benchmark systems live beside the tests (tests/settether/integrator/rigid_benchmarks.py)
sys.path.insert(0, str(Path(__file__).parent))
