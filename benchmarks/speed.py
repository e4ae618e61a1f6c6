"""Speed benchmark of the substructure model: cost per step against n, in one run.

Measures, in one process and one sitting (so that the machine's load affects every number
alike), the wall time per time step of ``settether run`` for several substructure counts on
the same physical case, and reports the ratios that the targets are about:

- cost per step ∝ n: the ratio (cost(n)/cost(n₀)) / (n/n₀) should stay near 1;
- the n = 6 case over 1500 s simulated within a minute: the projected wall time of
  set30-super-n6 from its measured cost per step.

Kernels are compiled (or loaded) before timing. Usage::

    python benchmarks/speed.py [--steps 300] [--n 3 6 12] [--json]
"""

from __future__ import annotations

import argparse
import json
import time

from settether.model.run import run as run_ffrf
from settether.scenario import load_scenario, with_overrides


def time_per_step(n: int, steps: int, dt: float) -> dict[str, float]:
    """Wall seconds per step of set30-super-n<n>-like runs over ``steps`` steps (warm)."""
    scenario = with_overrides(
        load_scenario("set30-super-n6"),
        [
            f"ffrf.substructures={n}",
            f"solver.dt={dt}",
            f"solver.t_end={steps * dt}",
            "output.every=10",
        ],
    )
    from settether.model.config import load_model_kernels

    kernels = load_model_kernels(scenario)  # compile or load before the clock starts
    start = time.perf_counter()
    result = run_ffrf(scenario, kernels=kernels)
    wall = time.perf_counter() - start
    if result.status != "completed":
        raise RuntimeError(f"n = {n}: {result.status}: {result.message}")
    stats = result.statistics
    return {
        "n": n,
        "steps": result.steps,
        "seconds_per_step": wall / result.steps,
        "iterations_per_step": float(stats.get("iterations_per_step", float("nan"))),
        "factorisations_per_1000_steps": float(
            stats.get("factorisations_per_1000_steps", float("nan"))
        ),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=300, help="steps timed per case")
    parser.add_argument("--n", type=int, nargs="+", default=[3, 6, 12], help="substructures")
    parser.add_argument(
        "--dt",
        type=float,
        default=None,
        help="time step (s); the scenario's if omitted",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    dt = args.dt if args.dt is not None else load_scenario("set30-super-n6").solver.dt
    rows = [time_per_step(n, args.steps, dt) for n in args.n]
    base = rows[0]
    for row in rows:
        row["linearity"] = (row["seconds_per_step"] / base["seconds_per_step"]) / (
            row["n"] / base["n"]
        )
    full = load_scenario("set30-super-n6")
    six = next((r for r in rows if r["n"] == 6), None)
    projected = (
        six["seconds_per_step"] * full.solver.t_end / dt if six is not None else float("nan")
    )
    report = {"dt": dt, "rows": rows, "projected_set30_super_n6_seconds": projected}
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    print(f"dt = {dt} s, {args.steps} steps per case (warm kernels)")
    print(f"{'n':>4} {'ms/step':>9} {'Newton it/step':>15} {'fact/1000':>10} {'linearity':>10}")
    for r in rows:
        print(
            f"{r['n']:>4} {1e3 * r['seconds_per_step']:>9.2f} {r['iterations_per_step']:>15.2f}"
            f" {r['factorisations_per_1000_steps']:>10.0f} {r['linearity']:>10.2f}"
        )
    print(f"projected set30-super-n6 (1500 s): {projected:.0f} s wall (target 60 s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
