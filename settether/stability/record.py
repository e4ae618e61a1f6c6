"""``docs/stability.md`` and its figures, generated: the answer to the supercritical question
(issue 8 item 4, MODEL.md §8).

``settether stability --record docs [--short]`` (:func:`record`) computes everything the page
states and writes ``docs/stability.md`` and ``docs/stability/*.png``; the page is never edited
by hand. It holds:

- the damping ratio ζ₁ of the first global bending mode in each plane (the straight, unspun
  linearisation, :func:`settether.api.damped_modes`) for the modal law at n = 1, 3, 6, 12 and
  for Kelvin–Voigt in both models (:data:`ZETA_CASES`);
- the growth rate σ of the steady spin (:func:`settether.api.stability`) at the paper's spin
  rates per law, discretisation and model (:data:`SIGMA_CASES`), and the stability charts
  for L = 30 m and 100 m (:data:`CHARTS`);
- the long nonlinear runs (:data:`LONG_RUNS`, one resumable sweep of
  :func:`settether.study.run_sweep` in ``runs/stability/``, so that a second ``record``
  reuses them), their measured whirl growth (:mod:`settether.whirl`) beside σ, and where
  geometric nonlinearity stops the growth;
- the drag experiment (:data:`DRAG_FORCES`): set30-super-n6 with the paper's drag, half and
  double of it, and without it, and what the difference between the runs is;
- the verdict on the paper's claim, with its conditions, derived from the numbers above.

``short=True`` divides every run's span by :data:`SHORT_DIVISOR` and takes
:data:`SHORT_CHART_POINTS` spin rates per chart curve: a test of the generator, not the answer
(the page says so at its top).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from settether import api, study
from settether.results import ResultsError, RunResult, load_result
from settether.scenario import Scenario
from settether.stability import figures
from settether.stability.spectrum import StabilityResult
from settether.whirl import whirl_of

__all__ = [
    "CHARTS",
    "DRAG_FORCES",
    "LONG_RUNS",
    "PAPER_RATES",
    "SIGMA_CASES",
    "ZETA_CASES",
    "Case",
    "LongRun",
    "drag_analysis",
    "record",
    "static_deflection",
]

#: the paper's spin rates (§5), rad/s, per tether length (m)
PAPER_RATES = {30.0: (0.02, 0.1, 1.0), 100.0: (0.4,)}
#: the long runs' spans are divided by this in ``short`` mode
SHORT_DIVISOR = 20.0
#: spin rates per stability-chart curve: full record, ``short`` mode
CHART_POINTS = 36
SHORT_CHART_POINTS = 6
#: the time span of the paper's runs at L = 30 m, s (§5, Fig. 8)
PAPER_SPAN = 1500.0
#: the longest span the three-e-folding rule asks for, s (issue 8 item 4)
LONGEST_SPAN = 20_000.0
#: e-folding times a long run should span
E_FOLDINGS = 3.0
#: a run's growth has stopped when its peak radius over the last fifth exceeds that over the
#: fourth by less than this factor (its linear growth over one fifth of a 3-e-folding run is
#: e^{0.6} = 1.8)
SATURATED = 1.1
#: a run has stopped growing when its second-half whirl rate is below this fraction of σ, or
#: its peaks are flat (:data:`SATURATED`) beyond r = L/2
#: (a slow linear growth, e-folding longer than the run, shows as a small late-fifth ratio
#: but a rate near σ: the set30-super-n6 modal run, 1.04 per fifth at 0.57 σ)
STOPPED = 0.1


@dataclass(frozen=True, kw_only=True)
class Case:
    """One model configuration: a built-in scenario, overrides, a model."""

    #: label in tables and figures
    label: str
    #: built-in scenario name
    base: str
    #: ``key=value`` overrides
    overrides: tuple[str, ...] = ()
    #: "ffrf" | "ancf"
    model: str = "ffrf"

    def scenario(self, extra: Sequence[str] = ()) -> Scenario:
        """The scenario with its model selected."""
        return api.select_model(api.load(self.base, [*self.overrides, *extra]), self.model)


def _kv(ratio: float) -> tuple[str, ...]:
    return ("damping.law=kelvin-voigt", f"damping.ratio={ratio:g}")


#: ζ₁ per damping law and discretisation, L = 30 m
ZETA_CASES = (
    *(Case(label=f"modal ξ = 0.05, FFRF n = {n}", base="set30-super-n6",
           overrides=(f"ffrf.substructures={n}",)) for n in (1, 3, 6, 12)),
    Case(label="Kelvin–Voigt ζ = 0.05, FFRF n = 6", base="set30-super-n6", overrides=_kv(0.05)),
    Case(label="Kelvin–Voigt ζ = 0.05, ANCF 16 el.", base="set30-super-n6",
         overrides=(*_kv(0.05), "ancf.elements=16"), model="ancf"),
    Case(label="Kelvin–Voigt ζ = 0.005, FFRF n = 6", base="set30-super-n6", overrides=_kv(0.005)),
)  # fmt: skip


def _laws(base: str, n: int, elements: tuple[int, ...], ns: tuple[int, ...]) -> tuple[Case, ...]:
    ffrf = [
        *(Case(label=f"FFRF n = {m}, modal ξ = 0.05", base=base,
               overrides=(f"ffrf.substructures={m}",)) for m in ns),
        Case(label=f"FFRF n = {n}, Kelvin–Voigt ζ = 0.05", base=base, overrides=_kv(0.05)),
        Case(label=f"FFRF n = {2 * n}, Kelvin–Voigt ζ = 0.05", base=base,
             overrides=(*_kv(0.05), f"ffrf.substructures={2 * n}")),
        Case(label=f"FFRF n = {n}, Kelvin–Voigt ζ = 0.005", base=base, overrides=_kv(0.005)),
        Case(label=f"FFRF n = {n}, no damping", base=base, overrides=("damping.law=none",)),
    ]  # fmt: skip
    ancf = [
        Case(label=f"ANCF {e} el., {name}", base=base,
             overrides=(*law, f"ancf.elements={e}"), model="ancf")
        for e in elements
        for name, law in (("Kelvin–Voigt ζ = 0.05", _kv(0.05)),
                          ("Kelvin–Voigt ζ = 0.005", _kv(0.005)),
                          ("no damping", ("damping.law=none",)))
    ]  # fmt: skip
    return (*ffrf, *ancf)


#: σ at the paper's spin rates: (tether length, cases); the pairs n / 2n and 16 / 32 elements
#: are the discretisation check
SIGMA_CASES = {
    30.0: _laws("set30-super-n6", 6, (16, 32), (1, 3, 6, 12)),
    100.0: _laws("set100-op-n15", 15, (16, 32), (15,)),
}


def _chart(base: str, n: int, elements: int) -> tuple[Case, ...]:
    return (
        Case(label=f"FFRF n = {n}, modal ξ = 0.05", base=base),
        Case(label=f"FFRF n = {n}, Kelvin–Voigt ζ = 0.05", base=base, overrides=_kv(0.05)),
        Case(label=f"FFRF n = {n}, none", base=base, overrides=("damping.law=none",)),
        Case(label=f"ANCF {elements} el., Kelvin–Voigt ζ = 0.05", base=base,
             overrides=(*_kv(0.05), f"ancf.elements={elements}"), model="ancf"),
        Case(label=f"ANCF {elements} el., none", base=base,
             overrides=("damping.law=none", f"ancf.elements={elements}"), model="ancf"),
    )  # fmt: skip


#: the stability charts: tether length → (Ω range in rad/s, curves)
CHARTS = {
    30.0: ((0.005, 1.2), _chart("set30-super-n6", 6, 16)),
    100.0: ((0.005, 0.5), _chart("set100-op-n15", 15, 24)),
}


@dataclass(frozen=True, kw_only=True)
class LongRun:
    """A long nonlinear run and the linearisation its growth is compared with."""

    #: the run's configuration (its spin rate is the scenario's ``spin.omega_final``)
    case: Case
    #: the run's span, s (before ``short`` division)
    t_end: float
    #: ``output.every`` of the run (None: the scenario's)
    every: int | None = None


def _long(label: str, base: str, law: tuple[str, ...], t_end: float, every: int | None,
          model: str = "ffrf") -> LongRun:  # fmt: skip
    extra = ("ancf.elements=16",) if model == "ancf" else ()
    return LongRun(case=Case(label=label, base=base, overrides=(*law, *extra), model=model),
                   t_end=t_end, every=every)  # fmt: skip


#: the long runs at 0.1 rad/s (the scenarios the lead seeds: same scenario, same hash) and the
#: paper's L = 100 m, 0.4 rad/s and L = 30 m, 1 rad/s cases as the paper ran them
LONG_RUNS = (
    *(_long(f"FFRF n = {n}, modal ξ = 0.05", f"set30-super-n{n}", (), 20_000.0, 40)
      for n in (1, 3, 6)),
    _long("FFRF n = 6, Kelvin–Voigt ζ = 0.05", "set30-super-n6", _kv(0.05), 3000.0, 20),
    _long("ANCF 16 el., Kelvin–Voigt ζ = 0.05", "set30-super-n6", _kv(0.05), 3000.0, 20, "ancf"),
    _long("FFRF n = 6, Kelvin–Voigt ζ = 0.005", "set30-super-n6", _kv(0.005), 10_000.0, 40),
    _long("ANCF 16 el., Kelvin–Voigt ζ = 0.005", "set30-super-n6", _kv(0.005), 10_000.0, 40,
          "ancf"),
    _long("L = 100 m, 0.4 rad/s, FFRF n = 15, modal ξ = 0.05", "set100-op-n15", (), 500.0, None),
    _long("L = 30 m, 1 rad/s, FFRF n = 6, modal ξ = 0.05", "set30-omega1-n6", (), 300.0, None),
)  # fmt: skip

#: drag experiment on set30-super-n6 over DRAG_SPAN: F per case, N/m (0: no drag)
DRAG_FORCES = {"none": 0.0, "half": 20e-6, "paper": 40e-6, "double": 80e-6}
#: its span and the two windows compared, s
DRAG_SPAN = 600.0
DRAG_WINDOWS = ((0.0, 100.0), (500.0, 600.0))


def static_deflection(scenario: Scenario, force_per_length: float) -> dict[str, float]:
    """Tip deflection of the clamped, unspun cantilever under a uniform load q: qL⁴/8EI
    (Euler–Bernoulli; the contactor carries no load at rest), m, per plane."""
    L, m = scenario.tether.length, scenario.tether.material
    return {
        "x": force_per_length * L**4 / (8.0 * m.EI_x),
        "z": force_per_length * L**4 / (8.0 * m.EI_z),
    }


def _drag_scenarios() -> dict[str, Scenario]:
    cases = {}
    for tag, force in DRAG_FORCES.items():
        law = [] if force == 0.0 else ["drag.enabled=true", f"drag.force_per_length={force!r}"]
        case = api.load("set30-super-n6", [f"solver.t_end={DRAG_SPAN!r}", *law])
        cases[tag] = case.replace(name=f"drag-{tag}")
    return cases


def drag_analysis(
    results: dict[str, RunResult], windows: Sequence[tuple[float, float]] = DRAG_WINDOWS
) -> dict[str, Any]:
    """What the drag changes (``results``: runs of the same scenario by tag, "none" without
    drag and any of the others of :data:`DRAG_FORCES` with it); Δ = z_F − z_0, z = X + iZ.

    - ``peak``: per drag case, max |Δ| over each of ``windows`` (m);
    - ``scaling``: the exponent p of peak ∝ F^p over the drag cases, per window (1: Δ is the
      linear response to the load; 0: a phase shift of the large whirl, which does not grow
      with F); ``ratio``: peak/F, per case and window (m per N/m);
    - from the end of the first window to the end of the run: ``forced``, the steady offset
      of Δ in inertial axes (m: the steady response to the load, which turns only by
      2π·span/period there), ``residual``, the rms of the rest (m), and ``lines``, the free
      whirls' co-rotating frequencies and amplitudes (rad/s, m), fitted jointly
      (:func:`_forced_and_free`); ``base_lines``: the strongest lines of z_0 itself (the whirl
      of the run without drag), to compare with.
    """
    none = results["none"]
    t0, z0 = none.time, _xz(none)
    out: dict[str, Any] = {"peak": {}, "ratio": {}, "forced": {}, "residual": {}, "lines": {}}
    theta = np.array([none.scenario.spin.angle(float(s)) for s in t0])
    start = windows[0][1]
    after = t0 >= start
    out["base_lines"] = _lines(t0[after], np.exp(1j * theta[after]) * z0[after])
    for tag, result in results.items():
        if tag == "none":
            continue
        t, z = result.time, _xz(result)
        if t.shape != t0.shape or not np.allclose(t, t0):
            raise ValueError(f"drag case {tag!r}: its time grid differs from the run without drag")
        d = z - z0
        force = result.scenario.drag.force_per_length
        out["peak"][tag] = [
            float(np.max(np.abs(d[(t >= a) & (t <= b)]), initial=0.0)) for a, b in windows
        ]
        out["ratio"][tag] = [p / force for p in out["peak"][tag]]
        forced, rest, lines = _forced_and_free(t[after], theta[after], d[after])
        out["forced"][tag] = forced
        out["residual"][tag] = float(np.sqrt(np.mean(np.abs(rest) ** 2)))
        out["lines"][tag] = lines
    tags = list(out["peak"])
    forces = np.log([results[tag].scenario.drag.force_per_length for tag in tags])
    out["scaling"] = [
        float(np.polyfit(forces, np.log([out["peak"][tag][k] for tag in tags]), 1)[0])
        for k in range(len(windows))
    ] if len(tags) > 1 else []  # fmt: skip
    return out


def _forced_and_free(
    t: np.ndarray, theta: np.ndarray, d: np.ndarray, count: int = 3
) -> tuple[float, np.ndarray, list[list[float]]]:
    """Δ(t) (inertial) ≈ c + Σ_k a_k e^{iω_k t} e^{−iθ(t)}: a steady offset c and free whirls
    at co-rotating frequencies ω_k (the ``count`` strongest lines of e^{iθ}Δ away from the
    offset's own line at +Ω, within the spectral resolution 2π/span), fitted jointly by
    least squares. Returns |c| (m), the rest e^{iθ}(Δ − c) (co-rotating) and [[ω_k, |a_k|]]."""
    rotating = np.exp(1j * theta) * d
    omega = float((theta[-1] - theta[0]) / (t[-1] - t[0]))
    resolution = 2.0 * np.pi / (t[-1] - t[0])
    found = [w for w, _ in _lines(t, rotating, 4 * count) if abs(w - omega) > resolution]
    frequencies = found[:count]
    basis = np.column_stack([np.exp(1j * theta), *(np.exp(1j * w * t) for w in frequencies)])
    coef, *_ = np.linalg.lstsq(basis, rotating, rcond=None)
    rest = rotating - coef[0] * np.exp(1j * theta)
    return (
        float(abs(coef[0])),
        rest,
        [[w, float(abs(a))] for w, a in zip(frequencies, coef[1:], strict=True)],
    )


def _xz(result: RunResult) -> np.ndarray:
    return result.contactor_position[:, 0] + 1j * result.contactor_position[:, 2]


def _lines(t: np.ndarray, z: np.ndarray, count: int = 3) -> list[list[float]]:
    """The ``count`` strongest lines (frequency rad/s, amplitude m) of z(t) (zero-padded
    spectrum; positive: e^{+iωt})."""
    n = 16 * t.size
    spectrum = np.fft.fft(z - np.mean(z), n) / t.size
    freq = 2.0 * np.pi * np.fft.fftfreq(n, d=float(np.mean(np.diff(t))))
    magnitude = np.abs(spectrum)
    peaks = [i for i in range(1, n - 1)
             if magnitude[i] >= magnitude[i - 1] and magnitude[i] >= magnitude[i + 1]]  # fmt: skip
    peaks.sort(key=lambda i: -magnitude[i])
    return [[float(freq[i]), float(magnitude[i])] for i in peaks[:count]]


def _stability(case: Case, omegas: Sequence[float]) -> StabilityResult:
    return api.stability(case.scenario(), omegas=omegas)


def _sigma_at(result: StabilityResult, omega: float) -> float | None:
    for p in result.points:
        if math.isclose(p.omega, omega, rel_tol=1e-12):
            return p.growth_rate
    return None


def _long_scenario(run: LongRun, divisor: float) -> Scenario:
    extra = [f"solver.t_end={run.t_end / divisor!r}"]
    if run.every is not None:
        extra.append(f"output.every={run.every}")
    s = run.case.scenario(extra)
    return s.replace(name=f"{s.name}-{s.damping.law}-{s.model}")


def _existing_run(runs: Path, scenario: Scenario) -> dict[str, Any] | None:
    """The row of ``scenario``'s run as ``runs`` holds it (any status: an interrupted run
    counts with the part it computed), or None when it holds no readable result."""
    directory = study.run_directory(runs, scenario)
    try:
        result = load_result(directory)
    except ResultsError:
        return None
    return {"directory": str(directory), "status": result.status, "skipped": True,
            "wall_seconds": result.wall_seconds}  # fmt: skip


def _radius(result: RunResult) -> np.ndarray:
    return np.hypot(result.contactor_position[:, 0], result.contactor_position[:, 2])


def _late_ratio(result: RunResult) -> float:
    """Peak radius over the last fifth / over the fourth fifth of the stored run."""
    r, t = _radius(result), result.time
    end = t[-1]
    late, before = t >= 0.8 * end, (t >= 0.6 * end) & (t < 0.8 * end)
    if not late.any() or not before.any() or np.max(r[before]) == 0.0:
        return math.nan
    return float(np.max(r[late]) / np.max(r[before]))


def _fmt(x: float | None, spec: str = ".4g") -> str:
    return "–" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, spec)


def record(
    out: str | Path = "docs",
    *,
    runs: str | Path = "runs/stability",
    short: bool = False,
    workers: int = 1,
    log: Callable[[str], None] | None = None,
    new_long_runs: bool = True,
) -> Path:
    """Compute and write ``out/stability.md`` and ``out/stability/*.png`` (module docstring);
    the long runs go to ``runs`` (resumable). Returns the page's path.

    ``new_long_runs=False``: the runs longer than the paper's span are not started; each is
    taken from ``runs`` as it is there (completed, or interrupted with the part it computed)
    or, if absent, listed as pending on the page (the other runs are run as usual)."""
    started = time.perf_counter()
    say = log or (lambda _text: None)
    out, runs = Path(out), Path(runs)
    figure_dir = out / "stability"
    figure_dir.mkdir(parents=True, exist_ok=True)
    divisor = SHORT_DIVISOR if short else 1.0
    points = SHORT_CHART_POINTS if short else CHART_POINTS
    lines: list[str] = []
    timing: dict[str, float] = {}

    # ζ₁ of the first global bending modes
    clock = time.perf_counter()
    zeta: list[tuple[Case, dict[str, float]]] = []
    for case in ZETA_CASES:
        rows = api.damped_modes(case.scenario())
        zeta.append((case, {r.kind: r.damping_ratio for r in rows if r.index == 1}))
        say(f"ζ₁: {case.label}: {zeta[-1][1]}")
    timing["damped modes"] = time.perf_counter() - clock

    # σ at the paper's rates
    clock = time.perf_counter()
    sigma: dict[float, list[tuple[Case, StabilityResult]]] = {}
    for length, cases in SIGMA_CASES.items():
        sigma[length] = []
        for case in cases:
            sigma[length].append((case, _stability(case, PAPER_RATES[length])))
            say(f"σ L = {length:g}: {case.label}: {sigma[length][-1][1].growth_rate}")
    timing["σ at the paper's rates"] = time.perf_counter() - clock

    # the charts
    clock = time.perf_counter()
    chart_files = {}
    for length, ((low, high), cases) in CHARTS.items():
        omegas = sorted({*np.geomspace(low, high, points).tolist(), *PAPER_RATES[length]})
        curves = [(case.label, _stability(case, omegas)) for case in cases]
        for case, result in curves:
            say(f"chart L = {length:g}: {case}: {len(result.points)} points")
        scenario = cases[0].scenario()
        fig = figures.stability_chart(
            curves, critical=figures.critical_speeds(scenario, high),
            marks={f"{w:g} rad/s (paper)": w for w in PAPER_RATES[length]},
            title=f"L = {length:g} m: growth rate of the steady spin",
        )  # fmt: skip
        fig.axes[0].set_xscale("log")
        path = figure_dir / f"chart-L{length:g}.png"
        fig.savefig(path, dpi=90)
        chart_files[length] = (path, curves)
    timing["stability charts"] = time.perf_counter() - clock

    # long runs and the drag experiment, one resumable sweep
    clock = time.perf_counter()
    long_scenarios = [_long_scenario(run, divisor) for run in LONG_RUNS]
    drag_scenarios = _drag_scenarios()
    kept = {
        i: _existing_run(runs, s)
        for i, s in enumerate(long_scenarios)
        if not new_long_runs and s.solver.t_end > PAPER_SPAN
    }
    to_run = [s for i, s in enumerate(long_scenarios) if i not in kept]
    rows = study.run_sweep(
        [*to_run, *drag_scenarios.values()], runs, workers=workers,
        on_done=lambda s: say(f"run {s['directory']}: {s['status']} ({s['wall_seconds']:.0f} s)"),
    )  # fmt: skip
    timing["nonlinear runs (this call)"] = time.perf_counter() - clock
    ran = iter(rows[: len(to_run)])
    long_rows = [kept[i] if i in kept else next(ran) for i in range(len(long_scenarios))]
    drag_rows = dict(zip(drag_scenarios, rows[len(to_run) :], strict=True))
    rows = [*(r for r in long_rows if r is not None), *drag_rows.values()]
    drag = drag_analysis({tag: load_result(row["directory"]) for tag, row in drag_rows.items()})

    # the page
    lines += _header(short)
    if not new_long_runs:
        lines += [
            "**The long runs as they stand**: the runs longer than the paper's "
            f"{PAPER_SPAN:g} s were taken from the run folder as they are (an interrupted run "
            "with the span it reached; a missing one is listed as pending), not run to their "
            "asked spans; the linear numbers (ζ₁, σ) do not depend on them.",
            "",
        ]
    lines += _zeta_section(zeta)
    lines += _sigma_section(sigma)
    lines += _chart_section(chart_files, out)
    long_table, long_facts = _long_section(long_scenarios, long_rows, figure_dir, out)
    lines += long_table
    lines += _drag_section(
        drag, drag_scenarios["paper"],
        api.stability(drag_scenarios["none"], omegas=[drag_scenarios["none"].spin.omega_final]),
        next(z.get("bending-z") for c, z in zeta if c.label == "modal ξ = 0.05, FFRF n = 6"),
    )  # fmt: skip
    lines += _verdict(sigma, long_facts)
    timing["total"] = time.perf_counter() - started
    lines += ["", "## Wall times of this generation", ""]
    lines += [f"- {name}: {seconds:.0f} s" for name, seconds in timing.items()]
    lines += [f"- run `{Path(r['directory']).name}`: {r.get('wall_seconds', math.nan):.0f} s "
              f"({'reused' if r.get('skipped') else 'computed now'})" for r in rows]  # fmt: skip
    page = out / "stability.md"
    page.write_text("\n".join(lines) + "\n")
    return page


def _header(short: bool) -> list[str]:
    lines = [
        "# Is the SET stable spun above its first bending frequency?",
        "",
        "Generated by `settether stability --record docs` (`settether.stability.record`); "
        "do not edit by hand. Method: MODEL.md §8, `settether stability`, `settether.whirl`.",
        "",
    ]
    if short:
        lines += [
            f"**Short mode** (`--short`): every nonlinear run's span is divided by "
            f"{SHORT_DIVISOR:g} and the charts have {SHORT_CHART_POINTS} spin rates per curve. "
            "The linear numbers (ζ₁, σ) are exact; the nonlinear runs are far too short to "
            "measure the slow growth rates: this page tests the generator, it does not answer "
            "the question. Regenerate without `--short`.",
            "",
        ]
    return lines


def _zeta_section(zeta: list[tuple[Case, dict[str, float]]]) -> list[str]:
    lines = [
        "## ζ₁: the damping ratio of the first global bending mode",
        "",
        "Complex eigenvalues of the straight, unspun, unstressed tether with its damping law "
        "(`settether modes --damped`), L = 30 m with the 3 kg contactor; ζ = −Re λ/|λ| of "
        "the first bending mode in each principal plane.",
        "",
        "| damping law, model | ζ₁ bending-x (EI = 38) | ζ₁ bending-z (EI = 21) |",
        "|---|---|---|",
    ]
    lines += [f"| {c.label} | {_fmt(z.get('bending-x'))} | {_fmt(z.get('bending-z'))} |"
              for c, z in zeta]  # fmt: skip
    modal = [(c.scenario().ffrf.substructures, z["bending-z"]) for c, z in zeta
             if c.scenario().damping.law == "modal"]  # fmt: skip
    ns, values = np.array([m[0] for m in modal]), np.array([m[1] for m in modal])
    slope = float(np.polyfit(np.log(ns), np.log(values), 1)[0])
    lines += [
        "",
        f"The modal law (paper eq. 20: ratio ξ = 0.05 on each substructure's own clamped "
        f"modes) gives the global first mode a ratio far below ξ that falls with n, ζ₁ ∝ "
        f"n^{slope:.2f} (least-squares over n = {', '.join(str(n) for n in ns)}): "
        f"{values[0]:.3g} at n = 1, {values[-1]:.3g} at n = {ns[-1]}. Why: the law is "
        "C = M V diag(2ξω_j) Vᵀ M on each substructure's own modes (cantilevers of length "
        "L/n, frequencies ω_j ∝ (n/L)²); on a global mode far slower than them it acts as a "
        "stiffness-proportional damping of retardation time ≈ 2ξ/ω_sub (ω_sub: the first), so "
        "ζ₁ ≈ ξω₁/ω_sub ∝ n⁻²: "
        + ", ".join(f"n = {n}: {_substructure_estimate(n):.2g}" for n in ns)
        + " (Euler–Bernoulli cantilever without the contactor, ω₁ the tether's first "
        "analytic bending frequency, bending-z). So the paper's comparison of the 'linear' "
        "n = 1 model (growing) with the 'non-linear' n = 3, 6 models (bounded over 1500 s) "
        f"compares damping ratios that differ by a factor "
        f"{values[0] / values[ns.tolist().index(6)]:.0f} (n = 1 vs n = 6), not linear with "
        "nonlinear kinematics alone. Kelvin–Voigt (C = βK, β = 2ζ/ω₁ on the lowest analytic "
        "bending frequency) gives every mode βω/2, the same in both models.",
        "",
    ]
    return lines


def _substructure_estimate(n: int, base: str = "set30-super-n6") -> float:
    """ζ₁ ≈ ξ ω₁/ω_sub for the modal law at n substructures (the bending-z plane): ω_sub =
    β₁² √(EI/ρA l⁴), l = L/n, β₁ the first root of cos β cosh β = −1 (clamped–free beam)."""
    from scipy.optimize import brentq

    from settether.analytic import first_bending_frequency

    scenario = api.load(base, [f"ffrf.substructures={n}"])
    m = scenario.tether.material
    beta = brentq(lambda b: math.cos(b) * math.cosh(b) + 1.0, 1.0, 3.0)
    l = scenario.tether.length / n
    omega_sub = beta**2 * math.sqrt(m.EI_z / (m.mass_per_length * l**4))
    return scenario.damping.ratio * first_bending_frequency(scenario) / omega_sub


def _sigma_section(sigma: dict[float, list[tuple[Case, StabilityResult]]]) -> list[str]:
    lines = [
        "## σ at the paper's spin rates",
        "",
        "Largest real part of the co-rotating eigenvalues about the small-deflection relative "
        "equilibrium (σ > 0: the steady spin is unstable, e-folding time 1/σ); '–': no "
        "small-deflection equilibrium there. The pairs n / 2n and 16 / 32 elements are the "
        "discretisation check.",
        "",
    ]
    for length, rows in sigma.items():
        rates = PAPER_RATES[length]
        lines += [
            f"L = {length:g} m:",
            "",
            "| model, damping | " + " | ".join(f"σ at {w:g} rad/s (1/s)" for w in rates) + " |",
            "|---|" + "---|" * len(rates),
        ]
        lines += [
            f"| {c.label} | " + " | ".join(_fmt(_sigma_at(r, w), ".4e") for w in rates) + " |"
            for c, r in rows
        ]
        lines.append("")
    return lines


def _chart_section(charts: dict[float, tuple[Path, Any]], out: Path) -> list[str]:
    lines = ["## Stability charts", ""]
    for length, (path, curves) in charts.items():
        failures = sorted({round(f.omega, 5) for _, r in curves for f in r.failures})
        lines += [
            f"![L = {length:g} m]({path.relative_to(out).as_posix()})",
            "",
            f"L = {length:g} m: σ against Ω (log axis), the analytic critical speeds and the "
            f"paper's rates marked. Spin rates without a small-deflection equilibrium (just "
            f"above a critical speed, before the fold): "
            f"{', '.join(f'{w:g}' for w in failures) or 'none'} rad/s.",
            "",
        ]
    return lines


def _long_section(scenarios, rows, figure_dir: Path, out: Path) -> tuple[list[str], list[dict]]:
    lines = [
        "## Long nonlinear runs",
        "",
        "Each run starts from the paper's initial state (the stress-free arc, tip 0.125 L off "
        "the axis, at rest, spun up over the ramp). σ: the linear growth rate at the run's "
        "spin rate; 'span asked': three e-folding times 3/σ or 20,000 s, whichever is "
        "shorter; 'measured': the whirl growth rate over the run's second half "
        "(`settether.whirl`); r: the contactor's distance from the spin axis; 'last fifth / "
        f"fourth fifth': ratio of their peak radii. A run has stopped growing when its measured "
        f"rate is below {STOPPED:g} σ (or, where σ ≤ 0, its ratio is ≤ {SATURATED:g}).",
        "",
        "| run | σ (1/s) | span asked (s) | span run (s) | status | measured (1/s) | "
        "measured/σ | peak r (m) | peak r / L | last fifth / fourth fifth |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    facts = []
    fig_curves = []
    for run, scenario, row in zip(LONG_RUNS, scenarios, rows, strict=True):
        sig = _sigma_at(
            api.stability(scenario, omegas=[scenario.spin.omega_final]),
            scenario.spin.omega_final,
        )
        asked = min(E_FOLDINGS / sig, LONGEST_SPAN) if sig and sig > 0 else LONGEST_SPAN
        if row is None:
            lines.append(
                f"| {run.case.label} | {_fmt(sig, '.4e')} | {asked:.5g} | – | pending (not "
                "run yet: `settether stability --record docs` runs it) | – | – | – | – | – |"
            )
            continue
        result = load_result(row["directory"])
        measured = whirl_of(result).growth_rate
        r = _radius(result)
        peak = float(np.max(r)) if r.size else math.nan
        late = _late_ratio(result)
        L = scenario.tether.length
        facts.append({"run": run, "sigma": sig, "measured": measured, "peak": peak,
                      "late": late, "length": L, "status": result.status,
                      "t_reached": result.t_reached, "asked": asked})  # fmt: skip
        ratio = measured / sig if measured is not None and sig else None
        lines.append(
            f"| {run.case.label} | {_fmt(sig, '.4e')} | {asked:.5g} | {result.t_reached:.5g} | "
            f"{result.status} | {_fmt(measured, '.4e')} | {_fmt(ratio, '.3g')} | "
            f"{peak:.3g} | {peak / L:.2f} | {_fmt(late, '.3g')} |"
        )
        fig_curves.append((run.case.label, result, L))
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 5))
    ax = fig.add_subplot()
    for label, result, L in fig_curves:
        ax.semilogy(result.time, np.maximum(_radius(result), 1e-6) / L, lw=0.7, label=label)
    ax.set(xlabel="t (s)", ylabel="r / L (contactor distance from the spin axis)",
           title="long nonlinear runs")  # fmt: skip
    ax.legend(fontsize="x-small")
    ax.grid(True, alpha=0.3)
    path = figure_dir / "long-runs.png"
    fig.savefig(path, dpi=90)
    lines += ["", f"![long runs]({path.relative_to(out).as_posix()})", ""]
    for f in facts:
        lines.append(f"- {f['run'].case.label}: {_growth_words(f)}")
    lines.append("")
    return lines, facts


def _stopped(f: dict[str, Any]) -> bool:
    """Whether a long run (its facts ``f``) has stopped growing (:data:`STOPPED`)."""
    sig, measured, late = f["sigma"], f["measured"], f["late"]
    flat = math.isfinite(late) and late <= SATURATED
    if flat and f["peak"] > 0.5 * f["length"]:
        return True  # swung out to r ~ L with flat peaks: on the large branch
    if sig is not None and sig > 0 and measured is not None:
        return measured < STOPPED * sig
    return flat


def _growth_words(f: dict[str, Any]) -> str:
    sig, measured = f["sigma"], f["measured"]
    span = f"over {f['t_reached']:.5g} s ({f['status']})"
    if f["status"] != "completed":
        grew = "" if measured is None else (
            f", growing over its second half at {measured:.3e} 1/s (σ = {_fmt(sig, '.3e')} 1/s)"
        )  # fmt: skip
        return (
            f"the run stopped at {f['t_reached']:.5g} s of the {f['asked']:.5g} s asked "
            f"({f['status']}){grew}, peak r = {f['peak']:.3g} m."
        )
    if measured is None:
        return f"{span}: too short for a growth fit; peak r = {f['peak']:.3g} m."
    if _stopped(f) and f["peak"] > 0.5 * f["length"]:
        return (f"{span}: grew (σ = {_fmt(sig, '.3e')} 1/s linear) and stopped at r ≈ "
                f"{f['peak']:.3g} m = {f['peak'] / f['length']:.2f} L: geometric "
                "nonlinearity bounds it, swung out on the large branch.")  # fmt: skip
    if _stopped(f):
        return (f"{span}: no growth over its last fifths (peak r {f['peak']:.3g} m); "
                f"measured {measured:.3e} 1/s beside σ = {_fmt(sig, '.3e')} 1/s.")  # fmt: skip
    return (f"{span}: still growing at its end (measured {measured:.3e} 1/s, σ = "
            f"{_fmt(sig, '.3e')} 1/s), peak r = {f['peak']:.3g} m.")  # fmt: skip


def _drag_section(
    drag: dict[str, Any], paper: Scenario, linear: StabilityResult | None, zeta_1: float | None
) -> list[str]:
    """The drag experiment (``linear``: the stability of the same scenario at its spin rate,
    whose lowest modes the free whirls are compared with; ``zeta_1``: its first mode's ratio)."""
    static = static_deflection(paper, DRAG_FORCES["paper"])
    windows = " and ".join(f"{a:g}–{b:g} s" for a, b in DRAG_WINDOWS)
    lines = [
        "## The drag (paper §5)",
        "",
        "The paper: under F = 40e-6 N/m the static deflection would be ≈ 0.1 m (L = 30 m); "
        "with and without the drag the contactor differs by two orders of magnitude less; "
        f"the drag does not change the stability. Closed form qL⁴/8EI: {static['x']:.3f} m "
        f"(EI = 38), {static['z']:.3f} m (EI = 21). Runs: set30-super-n6 (modal ξ = 0.05), "
        f"{DRAG_SPAN:g} s, without the drag and with F = "
        + ", ".join(f"{DRAG_FORCES[t]:g}" for t in ("half", "paper", "double"))
        + " N/m (switched on at t = 0). Δ: the contactor's X + iZ with the drag minus "
        f"without it; from {DRAG_WINDOWS[0][1]:g} s on it is fitted as a steady offset in "
        "inertial axes (the load turns once per orbit) plus free whirls at co-rotating "
        "frequencies ω_k.",
        "",
        f"| F (N/m) | max abs(Δ) over {windows} (m) | steady offset (m) | "
        "free whirls, co-rotating ω_k (rad/s): amplitude (m) |",
        "|---|---|---|---|",
    ]
    for tag in ("half", "paper", "double"):
        lines.append(
            f"| {DRAG_FORCES[tag]:g} | {', '.join(f'{v:.3g}' for v in drag['peak'][tag])} | "
            f"{drag['forced'][tag]:.3g} | "
            + ", ".join(f"{w:.4f}: {a:.3g}" for w, a in drag["lines"][tag])
            + " |"
        )
    p = drag["scaling"]
    linear_in_f = all(abs(x - 1.0) < 0.1 for x in p)
    lines += [
        "",
        "Δ ∝ F^p with p = "
        + ", ".join(f"{x:.3f}" for x in p)
        + f" over {windows}: "
        + (
            "the difference is the linear response to the load, not a phase shift of the "
            "large whirl (which would not grow with F)."
            if linear_in_f
            else "the difference is not linear in F."
        ),  # fmt: skip
    ]
    if linear is not None and linear.points:
        modes = linear.points[0].modes
        low = modes[np.argsort(modes[:, 1])][:2]
        mode_text = ", ".join(f"{f:.4f} rad/s (σ = {g:.2e} 1/s)" for g, f in low)
        found = ", ".join(f"{w:.4f}" for w, _ in drag["lines"]["paper"][:2])
        lines.append(
            f"The two strongest free whirls ({found} rad/s, within the spectral resolution "
            f"{2 * np.pi / (DRAG_SPAN - DRAG_WINDOWS[0][1]):.4f} rad/s) are the lowest modes of "
            f"the steady spin's linearisation at Ω = {linear.points[0].omega:g} rad/s: "
            f"{mode_text}, the first global bending modes, whose ratio under the modal law is "
            f"ζ₁ = {_fmt(zeta_1, '.2g')}: the load's sudden onset starts them and nothing "
            "damps them on the scale of the run (|σ|·span ≪ 1)."
        )
    ratio = max(drag["peak"]["paper"]) / static["x"]
    lines += [
        "",
        f"So: the steady offset ({drag['forced']['paper']:.3g} m at F = 40e-6 N/m, between "
        "the two planes' qL⁴/8EI) is the static deflection the paper estimates; the free "
        f"whirls it starts add as much again, so the contactor differs by up to "
        f"{max(drag['peak']['paper']):.3g} m, {ratio:.2g} times qL⁴/8EI (stiff plane), not "
        "two orders of magnitude less. A smooth onset of the load would not start the free "
        "whirls (not run: the scenario has no onset time).",
        "",
    ]
    return lines


def _verdict(sigma, facts) -> list[str]:
    """The verdict, every clause from the numbers of the page."""
    at = {c.label: _sigma_at(r, 0.1) for c, r in sigma[30.0]}
    internal = {label: v for label, v in at.items() if "no damping" not in label}
    unstable = all(v is not None and v > 0 for v in internal.values())
    modal6 = at.get("FFRF n = 6, modal ξ = 0.05")
    kv = [f for f in facts if "Kelvin" in f["run"].case.label and f["status"] == "completed"]
    saturated = [f for f in kv if _stopped(f)
                 and f["peak"] > 0.5 * f["length"]]  # fmt: skip
    lines = ["## Verdict", ""]
    if unstable:
        lines.append(
            "The paper's claim, that the n = 6 tether spun at 0.1 rad/s (above its first "
            "bending frequency) is stable, does not hold for the steady spin: with any internal "
            "damping the steady spin at 0.1 rad/s is linearly unstable, in both models ("
            + "; ".join(f"{label}: σ = {v:.3e} 1/s" for label, v in internal.items())
            + ")."
        )
    else:
        lines.append("Not every internal damping law makes the steady spin at 0.1 rad/s "
                     "unstable: see the σ table.")  # fmt: skip
    undamped = [v for label, v in at.items() if "no damping" in label and v is not None]
    if undamped and max(abs(v) for v in undamped) < figures.UNSTABLE_ABOVE:
        lines.append(
            f"Without damping it is neutrally stable (|σ| ≤ {max(abs(v) for v in undamped):.1e}"
            " 1/s, round-off): the gyroscopic stabilisation of the supercritical spin, which "
            "any internal damping destroys (Kelvin–Tait–Chetaev, MODEL.md §8)."
        )
    modal1 = at.get("FFRF n = 1, modal ξ = 0.05")
    if modal6 is not None and modal6 > 0:
        slow = 1.0 / modal6 > PAPER_SPAN
        lines.append(
            f"Under the paper's modal law (ξ = 0.05 per substructure; the global first mode's "
            f"ζ₁ far below ξ and falling with n) the n = 6 e-folding time is "
            f"{1 / modal6:.3g} s, {1 / modal6 / PAPER_SPAN:.2g} times the paper's "
            f"{PAPER_SPAN:g} s"
            + (
                ": what the paper saw as stability is growth too slow for its time span."
                if slow
                else "."
            )  # fmt: skip
        )
        if modal1 is not None and modal1 > modal6:
            lines.append(
                f"Its 'linear' n = 1 model grows faster (σ = {modal1:.3e} 1/s) because the "
                "modal law gives it a larger ζ₁, not (only) because its kinematics are linear."
            )
    growing = [f for f in facts if "modal" in f["run"].case.label and f["status"] == "completed"
               and f["measured"] is not None and not _stopped(f)]  # fmt: skip
    if growing:
        lines.append(
            "The long runs under the modal law bear this out: "
            + "; ".join(
                f"{f['run'].case.label} is still growing after {f['t_reached']:.5g} s "
                f"({f['measured']:.3e} 1/s over its second half, σ = {f['sigma']:.3e} 1/s), "
                f"at r = {f['peak']:.3g} m"
                for f in growing
            )  # fmt: skip
            + "."
        )
    if saturated:
        lines.append(
            "What bounds the growth is geometric nonlinearity, far out: "
            + "; ".join(
                f"{f['run'].case.label} stops at r ≈ {f['peak']:.3g} m "
                f"({f['peak'] / f['length']:.2f} L)"
                for f in saturated
            )  # fmt: skip
            + ", the tether swung out on the large, nearly synchronous branch."
        )
    lines += [
        "",
        "Conditions: the verdict depends on the damping law (internal, co-rotating damping "
        "destabilises; none leaves only the asymmetry bands), on the ζ₁ the first global mode "
        "actually gets (table above: the modal law's is an artefact of the substructuring), and "
        "on the time span against 1/σ.",
    ]
    # one paragraph per clause
    return [part for line in lines for part in ((line, "") if line else ())]
