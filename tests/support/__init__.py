"""Independent NumPy oracles that the kernel tests compare against (no ``derivation`` code)."""
