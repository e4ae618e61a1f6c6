"""Symbolic derivation of the substructure model (SymPy; CasADi kernels).

Import the submodules explicitly (e.g. ``from derivation.basis import modal_basis``): the
package itself imports nothing heavy.
"""
