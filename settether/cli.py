"""The ``settether`` command line: a thin layer over :mod:`settether.api`.

::

    settether run [SCENARIO] [--model ffrf|ancf] [--t-end T] [--dt DT] [--out DIR]
                  [--overwrite] [--no-plots] [--set key=value ...]
    settether modes [SCENARIO] [--model ffrf|ancf] [--damped] [--json]
    settether scenarios
    settether derive [SCENARIO] [--set key=value ...] [--force] [--json]
    settether verify [--level quick|full] [--json]
    settether sweep [SCENARIO] --grid key=v1,v2,... [--grid ...] [--model ffrf|ancf]
                    [--set key=value ...] [--out DIR] [--workers N | --scheduler ADDRESS]
    settether reproduce [--out DIR] [--workers N | --scheduler ADDRESS] [--short]
                        [--record DIR] [--set key=value ...]
    settether stability [SCENARIO] [--model ffrf|ancf] [--omega START:STOP:COUNT | W1,W2,...]
                        [--json] [--out DIR] [--set key=value ...]
    settether animate RUN_DIR [--out FILE] [--fps N] [--duration S]
    settether export RUN_DIR --format vtk [--out DIR]
    settether stability --record DIR [--short] [--runs DIR] [--workers N] [--no-new-long-runs]

Exit status: 0 when the command did its job (``run``: status "completed"; ``verify``: every
check passed; ``sweep``: every run completed); 1 when a run failed or was interrupted
(everything computed so far is written, and the reason is printed; SIGTERM counts as Ctrl-C),
a check failed or a spin rate of ``stability`` had no relative equilibrium; 2 for invalid
input (an invalid scenario names the key and the allowed range; an ``--out`` that holds
another run without ``--overwrite``; an unreadable results file) and for a run whose files
could not all be written (each named; the others are kept).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from settether import api, run_folder
from settether.frames import RunDataError
from settether.progress import ProgressBar, format_duration
from settether.results import ResultsError
from settether.scenario import Scenario, ScenarioError, load_scenario

__all__ = ["main"]

EXIT_OK, EXIT_RUN_NOT_COMPLETED, EXIT_USAGE = 0, 1, 2


class UsageError(ValueError):
    """Bad command-line input that is not a scenario field (exit status 2)."""


def _positive_int(text: str) -> int:
    """An argparse type: an integer ≥ 1."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text!r}")
    return value


def _spin_rates(text: str) -> list[float]:
    """An argparse type: ``START:STOP:COUNT`` (COUNT equally spaced rates, both ends included)
    or ``W1,W2,...``, rad/s, each finite and ≥ 0."""
    try:
        if ":" in text:
            start, stop, count = text.split(":")
            count = int(count)
            if count < 1:
                raise ValueError
            values = list(np.linspace(float(start), float(stop), count))
        else:
            values = [float(w) for w in text.split(",")]
    except ValueError:
        values = []
    if not values or not all(np.isfinite(w) and w >= 0.0 for w in values):
        raise argparse.ArgumentTypeError(
            f"must be START:STOP:COUNT (COUNT >= 1) or W1,W2,... with finite rates >= 0 rad/s, "
            f"got {text!r}"
        )
    return [float(w) for w in values]


def _output_directory(out: Path) -> Path:
    """``out``, created (with its parents) before any work is done, or a :class:`UsageError`
    naming it."""
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise UsageError(f"--out {str(out)!r} cannot be used as a directory: {error}") from error
    return out


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="settether",
        description="Flexible multibody dynamics of the spinning short electrodynamic tether "
        "(Valverde et al., Multibody System Dynamics 10, 2003).",
    )
    commands = parser.add_subparsers(dest="command", required=True)

    def scenario_arguments(sub: argparse.ArgumentParser, model: bool = True) -> None:
        sub.add_argument(
            "scenario", nargs="?", default="quick",
            help="built-in scenario name (see `settether scenarios`) or a TOML file; "
            "default: quick",
        )  # fmt: skip
        if model:
            sub.add_argument(
                "--model", choices=("ffrf", "ancf"), help="model (default: scenario's)"
            )
        sub.add_argument(
            "--set", dest="overrides", action="extend", nargs="+", default=[],
            metavar="KEY=VALUE", help="override scenario fields, e.g. spin.omega_final=0.02",
        )  # fmt: skip

    run = commands.add_parser("run", help="integrate a scenario, write results and plots")
    scenario_arguments(run)
    run.add_argument("--t-end", type=float, help="end time, s (solver.t_end)")
    run.add_argument("--dt", type=float, help="time step, s (solver.dt)")
    run.add_argument("--out", type=Path, help="output directory (default: runs/<scenario>)")
    run.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    run.add_argument(
        "--overwrite", action="store_true", help="replace the run already in --out (its files)"
    )

    modes = commands.add_parser("modes", help="linear natural frequencies vs analytic")
    scenario_arguments(modes)
    modes.add_argument("--json", action="store_true", help="print one JSON object")
    modes.add_argument(
        "--damped", action="store_true",
        help="complex eigenvalues with the scenario's damping law (ratio, damped frequency)",
    )  # fmt: skip

    commands.add_parser("scenarios", help="list the built-in scenarios")

    derive = commands.add_parser(
        "derive", help="derive and compile (or reuse) the FFRF kernels of a scenario"
    )
    scenario_arguments(derive, model=False)
    derive.add_argument("--force", action="store_true", help="rebuild even if cached")
    derive.add_argument("--json", action="store_true", help="print one JSON object")

    verify = commands.add_parser(
        "verify", help="cross-check FFRF, ANCF and the analytic solutions (settether.verify)"
    )
    verify.add_argument("--level", choices=("quick", "full"), default="quick")
    verify.add_argument("--json", action="store_true", help="print one JSON object")

    sweep = commands.add_parser(
        "sweep", help="run a grid of scenarios on local processes or a Dask cluster"
    )
    scenario_arguments(sweep)
    sweep.add_argument(
        "--grid", action="append", default=[], metavar="KEY=V1,V2,...", required=True,
        help="a sweep axis (repeat for a Cartesian product), e.g. spin.omega_final=0.05,0.1",
    )  # fmt: skip
    sweep.add_argument("--out", type=Path, help="sweep directory (default: runs/sweep-<name>)")
    where = sweep.add_mutually_exclusive_group()
    where.add_argument(
        "--workers", type=_positive_int, default=1, help="local processes (default 1)"
    )
    where.add_argument("--scheduler", help="address of a dask.distributed scheduler")
    sweep.add_argument("--plots", action="store_true", help="draw each run's plots")

    reproduce = commands.add_parser(
        "reproduce", help="the paper's Table I and Figs. 7-10 beside its findings"
    )
    reproduce.add_argument("--out", type=Path, default=Path("runs/reproduce"))
    where = reproduce.add_mutually_exclusive_group()
    where.add_argument(
        "--workers", type=_positive_int, default=1, help="local processes (default 1)"
    )
    where.add_argument("--scheduler", help="address of a dask.distributed scheduler")
    reproduce.add_argument(
        "--short", action="store_true", help="Table I and Figs. 7-8 only (no L = 100 m, ω = 1)"
    )
    reproduce.add_argument(
        "--record", type=Path, metavar="DIR",
        help="also write the reproduction record DIR/reproduction.md and its figures "
        "(settether.record), e.g. docs",
    )  # fmt: skip
    reproduce.add_argument(
        "--set", dest="overrides", action="extend", nargs="+", default=[],
        metavar="KEY=VALUE", help="override fields of every case, e.g. solver.t_end=100",
    )  # fmt: skip

    stability = commands.add_parser(
        "stability", help="linear stability of the steady spin: growth rates vs spin rate"
    )
    scenario_arguments(stability)
    stability.add_argument(
        "--omega", type=_spin_rates, metavar="START:STOP:COUNT|W1,W2,...",
        help="spin rates, rad/s (default: the scenario's spin.omega_final)",
    )  # fmt: skip
    stability.add_argument("--json", action="store_true", help="print one JSON object")
    stability.add_argument(
        "--out", type=Path, help="write stability.json, campbell.png, stability.png there"
    )

    animate = commands.add_parser(
        "animate", help="an animation of a run's tether and contactor (GIF, or MP4 with ffmpeg)"
    )
    animate.add_argument("run_dir", type=Path, metavar="RUN_DIR", help="a run's output folder")
    animate.add_argument(
        "--out", type=Path, help="the file, .gif or .mp4 (default: RUN_DIR/animation.gif)"
    )
    animate.add_argument("--fps", type=_positive_int, default=15, help="frames per second")
    animate.add_argument(
        "--duration", type=float, help="length of the animation, s (default: every stored "
        "frame at --fps, up to 20 s)",
    )  # fmt: skip

    export = commands.add_parser("export", help="a run as a ParaView time series (.pvd, .vtp)")
    export.add_argument("run_dir", type=Path, metavar="RUN_DIR", help="a run's output folder")
    export.add_argument("--format", choices=("vtk",), required=True)
    export.add_argument("--out", type=Path, help="output folder (default: RUN_DIR/vtk)")
    stability.add_argument(
        "--record", type=Path, metavar="DIR",
        help="generate DIR/stability.md and its figures (the whole answer; SCENARIO ignored)",
    )  # fmt: skip
    stability.add_argument(
        "--short", action="store_true", help="with --record: spans / 20, few spin rates"
    )
    stability.add_argument(
        "--runs", type=Path, default=Path("runs/stability"),
        help="with --record: the resumable folder of its nonlinear runs",
    )  # fmt: skip
    stability.add_argument(
        "--workers", type=_positive_int, default=1,
        help="with --record: local processes for its nonlinear runs (default 1)",
    )  # fmt: skip
    stability.add_argument(
        "--no-new-long-runs", dest="new_long_runs", action="store_false",
        help="with --record: take the runs longer than the paper's 1500 s from --runs as they "
        "are (interrupted ones with the span they reached; missing ones listed as pending)",
    )  # fmt: skip
    return parser


def _scenario(args: argparse.Namespace) -> Scenario:
    overrides = list(args.overrides)
    if getattr(args, "t_end", None) is not None:
        overrides.append(f"solver.t_end={args.t_end!r}")
    if getattr(args, "dt", None) is not None:
        overrides.append(f"solver.dt={args.dt!r}")
    return api.select_model(api.load(args.scenario, overrides), args.model)


def _run(args: argparse.Namespace) -> int:
    scenario = _scenario(args)
    out = args.out if args.out is not None else Path("runs") / scenario.name
    run_folder.prepare(out, overwrite=args.overwrite)  # refused before any work is done
    print(
        f"settether: running {scenario.name!r} with the {scenario.model} model to "
        f"t = {scenario.solver.t_end:g} s (dt = {scenario.solver.dt:g} s) -> {out}",
        file=sys.stderr,
    )
    bar = ProgressBar(scenario.solver.t_end)
    try:
        result = api.run(
            scenario, progress=bar, out=out, plots=not args.no_plots, overwrite=args.overwrite
        )
    finally:
        bar.close()
    summary = result.summary()
    peak = summary["contactor_max_abs"]
    print(
        f"settether: {result.status} at t = {result.t_reached:.6g} s after {result.steps} "
        f"steps in {format_duration(result.wall_seconds)} "
        f"({result.wall_seconds:.1f} s wall)",
        file=sys.stderr,
    )
    if result.message:
        print(f"settether: {result.message}", file=sys.stderr)
    print(
        f"settether: contactor max |X|, |Y|, |Z| = {peak['x']:.4g}, {peak['y']:.4g}, "
        f"{peak['z']:.4g} m; twist max {summary['twist_max_deg']:.3g} deg; energy balance "
        f"error {summary['energy_balance_error']:.2e}; results in {out}",
        file=sys.stderr,
    )
    for warning in summary["warnings"]:
        print(f"settether: warning: {warning}", file=sys.stderr)
    for name, why in result.write_errors.items():
        print(f"settether: could not write {out / name}: {why}", file=sys.stderr)
    if result.write_errors:
        return EXIT_USAGE
    return EXIT_OK if result.status == "completed" else EXIT_RUN_NOT_COMPLETED


def _modes(args: argparse.Namespace) -> int:
    if args.damped:
        return _damped_modes(args)
    scenario = api.for_modes(api.load(args.scenario, args.overrides), args.model)
    if args.json:
        print(json.dumps(api.modes_document(scenario), indent=2))
        return EXIT_OK
    print(f"{scenario.name} ({scenario.model}): linear natural frequencies, rad/s")
    _mode_table(
        api.modes(scenario),
        (("analytic", "omega_analytic", 14, ".8g"), ("rel. error", "relative_error", 11, ".2e")),
    )
    return EXIT_OK


def _damped_modes(args: argparse.Namespace) -> int:
    scenario = api.select_model(api.load(args.scenario, args.overrides), args.model)
    if args.json:
        print(json.dumps(api.damped_modes_document(scenario), indent=2))
        return EXIT_OK
    print(f"{scenario.name} ({scenario.model}, damping {scenario.damping.law}): damped modes")
    _mode_table(
        api.damped_modes(scenario),
        (("ratio", "damping_ratio", 12, ".6g"), ("omega_damped", "omega_damped", 14, ".8g")),
    )
    return EXIT_OK


def _mode_table(rows, columns: tuple[tuple[str, str, int, str], ...]) -> None:
    """Print mode rows: kind, index, ω and ``columns`` = (heading, attribute, width, format)."""
    print(
        f"{'kind':<10} {'index':>5} {'omega':>14} "
        + " ".join(f"{h:>{w}}" for h, _, w, _ in columns)
    )
    for row in rows:
        extra = " ".join(f"{getattr(row, a):>{w}{fmt}}" for _, a, w, fmt in columns)
        print(f"{row.kind:<10} {row.index:>5} {row.omega:>14.8g} {extra}")


def _scenarios(args: argparse.Namespace) -> int:
    for name in api.builtin_names():
        print(f"{name:<18} {load_scenario(name).description}")
    return EXIT_OK


def _derive(args: argparse.Namespace) -> int:
    from dataclasses import asdict

    from derivation.codegen import cache_dir
    from derivation.derive import derive
    from settether.model.config import kernel_config

    scenario = api.load(args.scenario, args.overrides)
    reports = derive(kernel_config(scenario), force=args.force)
    if args.json:
        document = {
            "scenario": scenario.name,
            "cache": str(cache_dir()),
            "kernels": [asdict(r) for r in reports],
        }
        print(json.dumps(document, indent=1))
        return EXIT_OK
    print(f"scenario: {scenario.name}")
    print(f"cache:    {cache_dir()}")
    print(f"key:      {reports[0].key}")
    for r in reports:
        state = "reused" if r.reused else "built"
        seconds = "-" if r.build_seconds is None else f"{r.build_seconds:.2f}"
        print(f"{r.name:24s} {state:6s} {r.size:9d} B {seconds:>7s} s  {r.path}")
    return EXIT_OK


def _verify(args: argparse.Namespace) -> int:
    from settether import verify

    try:
        report = verify.verify(
            level=args.level, progress=lambda m: print(f"verify: {m}", file=sys.stderr)
        )
    except RuntimeError as error:  # a comparison run failed: no check can be made
        print(f"settether: verify stopped: {error}", file=sys.stderr)
        return EXIT_RUN_NOT_COMPLETED
    print(json.dumps(report.to_dict(), indent=2) if args.json else report.table())
    return EXIT_OK if report.passed else EXIT_RUN_NOT_COMPLETED


def _report_run(summary: dict) -> None:
    """One line per finished run of a sweep."""
    state = "reused" if summary["skipped"] else summary["status"]
    seconds = summary.get("wall_seconds", 0.0)
    print(f"  {state:<11} {seconds:7.1f} s  {summary['directory']}", file=sys.stderr)


def _sweep(args: argparse.Namespace) -> int:
    from settether import study

    base = api.select_model(api.load(args.scenario, args.overrides), args.model)
    cases = study.grid(base, study.parse_grid(args.grid))
    out = args.out if args.out is not None else Path("runs") / f"sweep-{base.name}"
    _output_directory(out)
    where = f"the Dask scheduler {args.scheduler}" if args.scheduler else (
        f"{args.workers} local process{'es' if args.workers > 1 else ''}"
    )  # fmt: skip
    print(f"settether: {len(cases)} runs on {where} -> {out}", file=sys.stderr)

    client = _dask_client(args.scheduler)
    try:
        rows = study.run_sweep(
            cases, out, workers=args.workers, client=client, plots=args.plots,
            on_done=_report_run,
        )  # fmt: skip
    finally:
        if client is not None:
            client.close()
    index = out / study.INDEX
    completed = sum(row["status"] == "completed" for row in rows)
    print(f"settether: {completed}/{len(rows)} runs completed; index in {index}", file=sys.stderr)
    return EXIT_OK if completed == len(rows) else EXIT_RUN_NOT_COMPLETED


def _dask_client(address: str | None):
    """A client of the dask.distributed scheduler at ``address`` (None: none asked for)."""
    if not address:
        return None
    try:
        from dask.distributed import Client
    except ImportError as error:
        raise UsageError(
            "--scheduler needs dask.distributed: pip install 'settether[cluster]'"
        ) from error
    try:
        return Client(address, timeout=10)
    except OSError as error:
        raise UsageError(f"--scheduler {address!r} cannot be reached: {error}") from error
    except ValueError as error:  # dask's address parser
        raise UsageError(
            f"--scheduler {address!r} is not a scheduler address such as tcp://host:8786: {error}"
        ) from error


def _reproduce(args: argparse.Namespace) -> int:
    from settether import reproduce

    _output_directory(args.out)
    if args.record is not None:
        _output_directory(args.record)
    print(f"settether: reproducing the paper's cases -> {args.out}", file=sys.stderr)
    client = _dask_client(args.scheduler)
    try:
        written = reproduce.reproduce(
            args.out, workers=args.workers, client=client, overrides=args.overrides,
            long=not args.short, on_done=_report_run, record=args.record,
        )  # fmt: skip
    finally:
        if client is not None:
            client.close()
    print((args.out / "findings.md").read_text())
    if "table1" in written:
        print((args.out / "table1.md").read_text())
    print(f"settether: wrote {', '.join(str(p) for p in written.values())}", file=sys.stderr)
    return EXIT_OK


def _report_stability_point(found) -> None:
    """One line per spin rate of ``stability``, on stderr."""
    if hasattr(found, "message"):
        print(f"  Ω = {found.omega:.6g} rad/s: {found.message}", file=sys.stderr)
    else:
        print(
            f"  Ω = {found.omega:.6g} rad/s: σ = {found.growth_rate:.4e} 1/s "
            f"({found.wall_seconds:.2f} s)",
            file=sys.stderr,
        )


def _stability(args: argparse.Namespace) -> int:
    if args.record is not None:
        from settether.stability.record import record

        _output_directory(args.record)
        page = record(args.record, runs=args.runs, short=args.short, workers=args.workers,
                      new_long_runs=args.new_long_runs,
                      log=lambda text: print(f"  {text}", file=sys.stderr))  # fmt: skip
        print(f"settether: wrote {page}", file=sys.stderr)
        return EXIT_OK

    from settether.stability.spectrum import UNSTABLE_ABOVE

    scenario = api.select_model(api.load(args.scenario, args.overrides), args.model)
    if args.out is not None:
        _output_directory(args.out)
    count = len(args.omega) if args.omega else 1
    print(
        f"settether: linear stability of {scenario.name!r} ({scenario.model}, damping "
        f"{scenario.damping.law}) at {count} spin rate(s)",
        file=sys.stderr,
    )
    result = api.stability(
        scenario, omegas=args.omega, out=args.out, on_point=_report_stability_point
    )
    if args.json:
        print(json.dumps(result.to_dict(), indent=2))
    else:
        print(f"{scenario.name} ({scenario.model}, damping {scenario.damping.law}): "
              "steady spin, co-rotating frame")  # fmt: skip
        print(f"{'omega':>10} {'growth rate':>12} {'frequency':>11} {'e-fold':>10} "
              f"{'tip offset':>10} {'wall':>6}")  # fmt: skip
        print(f"{'rad/s':>10} {'1/s':>12} {'rad/s':>11} {'s':>10} {'m':>10} {'s':>6}")
        for p in result.points:
            efold = (
                f"{1.0 / p.growth_rate:10.4g}" if p.growth_rate > UNSTABLE_ABOVE else f"{'-':>10}"
            )
            print(f"{p.omega:>10.5g} {p.growth_rate:>12.4e} {p.frequency:>11.5g} {efold} "
                  f"{p.tip_offset:>10.4g} {p.wall_seconds:>6.2f}")  # fmt: skip
        for f in result.failures:
            print(f"{f.omega:>10.5g} no relative equilibrium: {f.message}")
    if args.out is not None:
        print(f"settether: wrote stability.json and the figures in {args.out}", file=sys.stderr)
    if result.interrupted:
        print("settether: interrupted; the spin rates done so far are kept", file=sys.stderr)
    return EXIT_OK if not (result.failures or result.interrupted) else EXIT_RUN_NOT_COMPLETED


def _output_file(out: Path) -> Path:
    """``out``, a file that can be written (its folder created), or a :class:`UsageError`."""
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        with open(out, "ab"):
            pass
    except OSError as error:
        raise UsageError(f"--out {str(out)!r} cannot be written: {error}") from error
    return out


def _animate(args: argparse.Namespace) -> int:
    import time

    out = args.out if args.out is not None else args.run_dir / "animation.gif"
    existed = out.exists()
    _output_file(out)
    started = time.perf_counter()
    try:
        api.animate(args.run_dir, out, fps=args.fps, duration=args.duration)
    except BaseException:
        if not existed:  # leave no empty file behind
            out.unlink(missing_ok=True)
        raise
    seconds = time.perf_counter() - started
    print(f"settether: wrote {out} in {seconds:.1f} s", file=sys.stderr)
    return EXIT_OK


def _export(args: argparse.Namespace) -> int:
    import time

    out = _output_directory(args.out if args.out is not None else args.run_dir / args.format)
    started = time.perf_counter()
    pvd = api.export(args.run_dir, out, format=args.format)
    seconds = time.perf_counter() - started
    print(f"settether: wrote {pvd} in {seconds:.1f} s", file=sys.stderr)
    return EXIT_OK


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the exit status."""
    parser = _parser()
    args = parser.parse_args(argv)
    command = {
        "run": _run,
        "modes": _modes,
        "scenarios": _scenarios,
        "derive": _derive,
        "verify": _verify,
        "sweep": _sweep,
        "reproduce": _reproduce,
        "stability": _stability,
        "animate": _animate,
        "export": _export,
    }
    try:
        return command[args.command](args)
    except ScenarioError as error:
        print(f"settether: invalid scenario: {error}", file=sys.stderr)
        return EXIT_USAGE
    except (UsageError, ResultsError, RunDataError) as error:
        print(f"settether: {error}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("settether: interrupted", file=sys.stderr)
        return EXIT_RUN_NOT_COMPLETED
    except _cache_directory_error() as error:
        print(f"settether: {error}", file=sys.stderr)
        return EXIT_USAGE


def _cache_directory_error() -> type[Exception]:
    """The kernel cache's unusable-directory error, imported only while an exception is being
    handled (:mod:`derivation.codegen` loads CasADi, which most commands never need)."""
    from derivation.codegen import CacheDirectoryError

    return CacheDirectoryError


if __name__ == "__main__":
    sys.exit(main())
