"""CPU time of the compiled kernels' own C code, per substructure, for one scenario.

Each kernel's C function, the one-substructure function CasADi generated (the map over the
n substructures is CasADi's, outside it), is called by its address from a compiled loop
(Numba), so that neither CasADi's nor ctypes' call overhead enters. It is fed a state of the
scenario (its consistent initial state, velocities and accelerations filled in at random) and
timed on the process's CPU clock: the best of ``--repeat`` means over ``--calls`` calls, µs,
with the library size and the compile seconds the cache recorded when it was built. The
kernels are compiled (or loaded from the cache) first. Usage::

    python benchmarks/kernels.py [SCENARIO] [--kernels newton tangent ...] [--calls 20000]
                                 [--repeat 5] [--json]

Run with an earlier commit's worktree first on ``PYTHONPATH`` to time its kernels the same way.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import time

import numpy as np

#: the case the speed figures are quoted for
CASE = "set30-super-n6"
#: kernels timed by default: the integrator's fused fast path
DEFAULT_KERNELS = ("newton", "tangent", "forces")


def _inputs(system, state, rng) -> dict[str, np.ndarray]:
    """One substructure's inputs by name, from the middle substructure of ``state``."""
    lay = system.layout
    k = lay.n // 2
    q, lam = state.q, state.lam
    qd, qdd = rng.normal(size=q.size), rng.normal(size=q.size)
    x = lay.local_x(q)[:, k]
    return {
        "x": x,
        "xd": lay.local_x(qd)[:, k],
        "xdd": lay.local_x(qdd)[:, k],
        "a": lay.local_x(qdd)[:, k],
        "a0": system.a_ref[:, k],
        "f": rng.normal(size=3),
        "y": lay.local_y(q)[:, k],
        "yd": lay.local_y(qd)[:, k],
        "lam": lam[12 * (k + 1) : 12 * (k + 2)],
    }


def _loop():
    """A compiled loop calling a CasADi C function ``calls`` times by address."""
    import numba

    signature = ctypes.CFUNCTYPE(
        ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
        ctypes.c_int,
    )  # fmt: skip

    def make(address: int):
        function = signature(address)

        @numba.njit(cache=False)
        def run(arg, res, iw, w, calls):
            status = 0
            pointers = (arg.ctypes.data, res.ctypes.data, iw.ctypes.data, w.ctypes.data)
            for _ in range(calls):
                status |= function(pointers[0], pointers[1], pointers[2], pointers[3], 0)
            return status

        return run

    return make


def time_kernels(scenario, names, *, calls: int, repeat: int) -> list[dict[str, object]]:
    """Per kernel: µs per substructure call (best of ``repeat``), library bytes, build s."""
    import casadi as ca

    from settether.integrator import consistent_initial_state
    from settether.model.config import integrator_options
    from settether.model.run import build_system

    system, q0 = build_system(scenario)
    options = integrator_options(scenario, system, q0)
    state = consistent_initial_state(system, q0, np.zeros_like(q0), options=options)
    values = _inputs(system, state, np.random.default_rng(1))
    make = _loop()
    rows = []
    for name in names:
        record = system.kernels.records[name]
        function = ca.external(name, record.path)
        inputs = [np.ascontiguousarray(values[function.name_in(i)]) for i in range(function.n_in())]
        outputs = [np.zeros(function.nnz_out(i)) for i in range(function.n_out())]
        arg = np.array([a.ctypes.data for a in inputs], dtype=np.uint64)
        res = np.array([a.ctypes.data for a in outputs], dtype=np.uint64)
        iw = np.zeros(max(function.sz_iw(), 1), dtype=np.int64)
        w = np.zeros(max(function.sz_w(), 1))
        library = ctypes.CDLL(record.path)
        run = make(ctypes.cast(getattr(library, name), ctypes.c_void_p).value)
        if run(arg, res, iw, w, 1) != 0:
            raise RuntimeError(f"{name} failed")
        best = float("inf")
        for _ in range(repeat):
            start = time.process_time()
            run(arg, res, iw, w, calls)
            best = min(best, (time.process_time() - start) / calls)
        rows.append(
            {
                "kernel": name,
                "us_per_call": 1e6 * best,
                "library_bytes": record.size,
                "build_seconds": record.build_seconds,
            }
        )
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default=CASE)
    parser.add_argument("--kernels", nargs="+", default=list(DEFAULT_KERNELS))
    parser.add_argument("--calls", type=int, default=20000)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--json", action="store_true", help="print the rows as JSON")
    args = parser.parse_args(argv)
    from settether import api
    from settether.model.config import load_model_kernels

    scenario = api.load(args.scenario)
    kernels = load_model_kernels(scenario)
    rows = time_kernels(scenario, args.kernels, calls=args.calls, repeat=args.repeat)
    if args.json:
        print(json.dumps(rows, indent=1))
        return 0
    n_a, n = kernels.n_amplitudes, kernels.config.n_substructures
    print(f"{args.scenario}: n = {n}, n_a = {n_a}, kernels {kernels.key[:12]}")
    print(f"{'kernel':24s} {'µs/call':>8} {'µs × n':>8} {'bytes':>9} {'build s':>8}")
    for row in rows:
        print(
            f"{row['kernel']:24s} {row['us_per_call']:8.2f} {n * row['us_per_call']:8.1f}"
            f" {row['library_bytes']:9d} {row['build_seconds']:8.2f}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
