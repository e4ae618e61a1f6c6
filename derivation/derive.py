"""``settether derive [--force] [--json]``: build or reuse the kernels of the default set-up.

The default configuration is the paper's reduced tether (MODEL.md §1: L = 30 m, n = 6, 2 modes
of each kind, m = 10 finite elements, modal damping ξ = 0.05, rotary inertia included).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from dataclasses import asdict, dataclass

from derivation.codegen import CompileOptions, cache_dir
from derivation.kernels import KERNEL_NAMES, KernelConfig, load_kernels


@dataclass(frozen=True, kw_only=True)
class KernelReport:
    """One kernel of :func:`derive`."""

    #: kernel name
    name: str
    #: shared library path ("" for the uncompiled fallback)
    path: str
    #: cache key of the configuration (hex SHA-256)
    key: str
    #: SHA-256 of the library file (hex)
    sha256: str
    #: library size, bytes
    size: int
    #: seconds spent generating and compiling it when it was built (None uncompiled), s
    build_seconds: float | None
    #: True when this call reused the cached library
    reused: bool


def paper_config(*, tether_length: float = 30.0, n_substructures: int = 6) -> KernelConfig:
    """The paper's tether (MODEL.md §1) cut into ``n_substructures`` (lengths in m)."""
    from derivation.parameters import ModeCounts, SubstructureProperties

    # Cu–Be tether data of Valverde et al. (2003), restated in MODEL.md §1.
    young = 132e9  # E, Pa
    poisson = 0.3  # ν
    density = 8245.2  # ρ, kg/m³
    area = 4.16e-6  # A, m²
    EI_x, EI_z = 38.0, 21.0  # N·m²
    shear = young / (2.0 * (1.0 + poisson))  # G, Pa
    polar = (EI_x + EI_z) / young  # J = I_x + I_z, m⁴ (the paper's eq. 6)
    props = SubstructureProperties(
        length=tether_length / n_substructures,
        EI_x=EI_x,
        EI_z=EI_z,
        EA=young * area,
        GJ=shear * polar,
        rho_A=density * area,
        rho_J=density * polar,
    )
    return KernelConfig(
        props=props,
        modes=ModeCounts(bending_u=2, bending_w=2, axial=2, torsion=2),
        n_fe=10,
        n_substructures=n_substructures,
        rotary_inertia=True,
        damping_law="modal",
        damping_value=0.05,
    )


def derive(force: bool = False, *, options: CompileOptions | None = None) -> list[KernelReport]:
    """Build (or, unless ``force``, reuse) every kernel of :func:`paper_config`."""
    kernels = load_kernels(paper_config(), options=options, force=force)
    reports = []
    for name in KERNEL_NAMES:
        record = kernels.records.get(name)
        reports.append(
            KernelReport(
                name=name,
                path=record.path if record else "",
                key=kernels.key,
                sha256=record.sha256 if record else "",
                size=record.size if record else 0,
                build_seconds=record.build_seconds if record else None,
                reused=kernels.reused,
            )
        )
    return reports


def main(argv: Sequence[str] | None = None) -> int:
    """Command line of ``settether derive``; returns the exit status."""
    parser = argparse.ArgumentParser(
        prog="settether derive",
        description="Build or reuse the compiled substructure kernels of the default set-up.",
    )
    parser.add_argument("--force", action="store_true", help="rebuild even if cached")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    reports = derive(force=args.force)
    if args.json:
        document = {"cache": str(cache_dir()), "kernels": [asdict(r) for r in reports]}
        json.dump(document, sys.stdout, indent=1)
        sys.stdout.write("\n")
        return 0
    print(f"cache: {cache_dir()}")
    print(f"key:   {reports[0].key}")
    for r in reports:
        state = "reused" if r.reused else "built"
        seconds = "-" if r.build_seconds is None else f"{r.build_seconds:.2f}"
        print(f"{r.name:24s} {state:6s} {r.size:9d} B {seconds:>7s} s  {r.path}")
    return 0
