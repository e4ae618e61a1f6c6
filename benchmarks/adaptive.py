"""Error-controlled against fixed steps on a scenario (default set30-super-n6), in one sitting.

Runs the scenario with fixed steps (its ``solver.dt``) and with ``solver.adaptive`` at each
``--tolerance``, and against a finer fixed-step reference (Δt / ``--refine``, run here unless
``--reference`` names the folder of such a run, e.g. one made by ``settether run
set30-super-n6 --dt 0.0125 --set output.every=4 --out DIR``) prints per run: steps, mean Δt,
Newton iterations and factorisations per step, rejected steps, CPU time (the process's own:
the machine is shared) and its ratio to the fixed-step run's, the same of the wall time (the
process's first run also loads the compiled code, ≈ 0.4 s: the reference's, unless it is
given), and the contactor's largest distance from the reference over the stored times the two
share (the output grid, m). Usage::

    python benchmarks/adaptive.py [--scenario set30-super-n6] [--tolerance 1e-6 4e-7]
                                  [--reference DIR] [--refine 4] [--t-end T]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from settether import api
from settether.results import load_result


def timed(scenario):
    """The run of ``scenario``, its CPU and wall seconds."""
    started, wall = time.process_time(), time.perf_counter()
    result = api.run(scenario, plots=False)
    return result, time.process_time() - started, time.perf_counter() - wall


def contactor_error(result, reference) -> float:
    """max |r − r_ref| over the stored times of ``result`` that ``reference`` also stored, m."""
    index = np.searchsorted(reference.time, result.time - 1e-9)
    index = np.minimum(index, reference.time.size - 1)
    shared = np.abs(reference.time[index] - result.time) < 1e-9
    difference = reference.contactor_position[index[shared]] - result.contactor_position[shared]
    return float(np.max(np.linalg.norm(difference, axis=1)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="set30-super-n6")
    parser.add_argument("--tolerance", type=float, nargs="+", default=[1e-6, 4e-7])
    parser.add_argument("--reference", help="folder of a finer fixed-step run of the scenario")
    parser.add_argument("--refine", type=int, default=4)
    parser.add_argument("--t-end", type=float)
    args = parser.parse_args()
    overrides = [] if args.t_end is None else [f"solver.t_end={args.t_end}"]
    base = api.load(args.scenario, overrides)
    if args.reference is not None:
        reference = load_result(args.reference)
    else:
        dt, every = base.solver.dt / args.refine, base.output.every * args.refine
        reference = api.run(
            api.load(args.scenario, [*overrides, f"solver.dt={dt}", f"output.every={every}"]),
            plots=False,
        )
    fixed, fixed_cpu, fixed_wall = timed(base)
    runs = [("fixed", fixed, fixed_cpu, fixed_wall)]
    for tolerance in args.tolerance:
        scenario = api.load(
            args.scenario,
            [*overrides, "solver.adaptive=true", f"solver.error_tolerance={tolerance}"],
        )
        runs.append((f"adaptive {tolerance:g} m", *timed(scenario)))
    print(
        "run | steps | mean dt (s) | it/step | fact/step | rejected | CPU (s) | ratio | "
        "wall (s) | ratio | error (m)"
    )
    for name, result, cpu, wall in runs:
        stats = result.statistics
        mean_dt = stats.get("dt_mean", base.solver.dt)
        print(
            f"{name} | {result.steps} | {mean_dt:.4g} | {stats['iterations_per_step']:.3f} | "
            f"{stats['factorisations_per_1000_steps'] / 1000:.3f} | "
            f"{stats.get('rejected_steps', 0)} | {cpu:.1f} | {fixed_cpu / cpu:.2f} | "
            f"{wall:.1f} | {fixed_wall / wall:.2f} | "
            f"{contactor_error(result, reference):.3g}"
        )


if __name__ == "__main__":
    main()
