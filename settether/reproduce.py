"""The paper's Table I and Figures 7–10 (Valverde et al. 2003, §5), recomputed, beside the
paper's stated findings (MODEL.md §6) measured on what this code computes.

``settether reproduce [--out DIR] [--workers N | --scheduler ADDRESS]`` runs the paper's cases
as one sweep (:mod:`settether.study`: resumable, local processes or a Dask cluster) and writes
into ``DIR`` (default ``runs/reproduce``):

- ``table1.csv``, ``table1.md``: the natural frequencies of the clamped tether with the
  contactor for L = 30 and 100 m (both principal planes, torsion, axial): analytic
  (:mod:`settether.analytic`), the FFRF model at the paper's n (6 and 15) and the ANCF
  reference at its scenario's element count, with the relative errors;
- ``fig7.png``: the contactor's trajectory and its X–Z projection, n = 6 at ω = 0.1 rad/s;
- ``fig8.png``: X, Z, Y of the contactor for n = 1 (dotted), 3 (dashed), 6 (solid) at the
  subcritical ω = 0.02 rad/s (a–c) and the supercritical ω = 0.1 rad/s (d–f);
- ``fig9.png``, ``fig10.png``: L = 100 m, n = 15, ω = 0.4 rad/s: the contactor's X–Z path and
  the tether's X–Y shapes;
- ``omega1.png``: L = 30 m at ω = 1 rad/s: the tether's shapes;
- ``twist.png``: the twist of the last section relative to the first, n = 6 at ω = 0.1 rad/s;
- ``findings.json``, ``findings.md``: each finding of the paper (its words, its number) next to
  the value measured here and whether it holds. The paper's findings come from one model at a
  modest resolution; they are hypotheses to test, not targets (MODEL.md §6): a finding that
  does not hold is a result, and the command still succeeds.

Every run lives in ``DIR/runs/<case>-<hash>/`` with its own results, summary and plots.
``--record docs`` also writes the committed record ``docs/reproduction.md`` with its figures
(:mod:`settether.record`).
"""

from __future__ import annotations

import csv
import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from settether import api, study
from settether.plots import contactor_xz, tether_snapshots, twist_history
from settether.results import RunResult, json_ready, load_result

__all__ = [
    "FIGURE_8_CASES",
    "Finding",
    "LONG_CASES",
    "findings",
    "figure_7",
    "figure_8",
    "figure_9",
    "figure_10",
    "findings_markdown",
    "omega_one_shapes",
    "reproduce",
    "table_markdown",
    "table_one",
    "twist_start_up",
]

#: Fig. 8: (ω label, n) → built-in scenario (L = 30 m, 10 s ramp, 1500 s)
FIGURE_8_CASES = {
    (regime, n): f"set30-{regime}-n{n}" for regime in ("sub", "super") for n in (1, 3, 6)
}
#: Figs. 9–10 (L = 100 m, n = 15, ω = 0.4 rad/s) and the ω = 1 rad/s case of §5
LONG_CASES = {"fig9": "set100-op-n15", "omega1": "set30-omega1-n6"}
#: Table I: tether length (m) → the scenario whose n, FE and mode counts the paper used there
TABLE_ONE_SCENARIOS = {30.0: "set30-super-n6", 100.0: "set100-op-n15"}
#: the page that answers the stability question (:mod:`settether.stability.record`)
STABILITY_PAGE = "docs/stability.md"
#: §5's drag case: set30-super-n6 with the paper's drag (F = 40e-6 N/m), compared with Fig. 8's
DRAG_CASE = ("set30-super-n6", ("drag.enabled=true",))
#: "two orders of magnitude less": the drag's effect counts as that when it is below the
#: static deflection by more than 10^1.5 (the geometric midpoint of one and two orders)
ORDERS_LESS = 10.0**1.5
#: line style of each n in Fig. 8 (the paper's legend)
STYLES = {1: ":", 3: "--", 6: "-"}


def table_one(overrides: Sequence[str] = ()) -> list[dict[str, Any]]:
    """Rows of Table I: ``length`` (m), ``kind``, ``index``, ``analytic``, ``ffrf``, ``ancf``
    (rad/s) and their relative errors ``ffrf_error``, ``ancf_error``; ``overrides``
    (``key=value``) apply to both scenarios."""
    rows = []
    for length, name in TABLE_ONE_SCENARIOS.items():
        scenario = api.load(name, list(overrides))
        ffrf = {(r.kind, r.index): r for r in api.modes(scenario, model="ffrf")}
        ancf = {(r.kind, r.index): r for r in api.modes(scenario, model="ancf")}
        for key, row in ffrf.items():
            other = ancf.get(key)
            rows.append(
                {
                    "length": length,
                    "kind": row.kind,
                    "index": row.index,
                    "analytic": row.omega_analytic,
                    "ffrf": row.omega,
                    "ffrf_error": row.relative_error,
                    "ancf": other.omega if other else math.nan,
                    "ancf_error": other.relative_error if other else math.nan,
                }
            )
    return rows


def figure_7(result: RunResult) -> Figure:
    """Fig. 7: the contactor's trajectory in space and its X–Z projection."""
    fig = Figure(figsize=(12, 5.5))
    space = fig.add_subplot(1, 2, 1, projection="3d")
    plane = fig.add_subplot(1, 2, 2)
    pos = result.contactor_position
    space.plot(pos[:, 0], pos[:, 2], pos[:, 1], lw=0.5)
    space.set(xlabel="X (m)", ylabel="Z (m)", zlabel="Y (m)")
    plane.plot(pos[:, 0], pos[:, 2], lw=0.5)
    plane.plot([0.0], [0.0], "k+", ms=12)
    plane.set_aspect("equal", adjustable="datalim")
    plane.set(xlabel="X (m)", ylabel="Z (m)")
    plane.grid(True, alpha=0.3)
    fig.suptitle(f"Fig. 7: contactor trajectory, {_label(result)}")
    return fig


def figure_8(results: dict[tuple[str, int], RunResult]) -> Figure:
    """Fig. 8: contactor X, Z, Y against time, n = 1, 3, 6, sub- and supercritical."""
    fig = Figure(figsize=(15, 8))
    axes = fig.subplots(2, 3, sharex=True)
    letters = iter("abcdef")
    omega = {regime: r.scenario.spin.omega_final for (regime, _), r in results.items()}
    for row, regime in enumerate(("sub", "super")):
        for column, (axis, name) in enumerate(((0, "X"), (2, "Z"), (1, "Y"))):
            ax = axes[row, column]
            for (case_regime, n), result in sorted(results.items()):
                if case_regime == regime:
                    ax.plot(
                        result.time, result.contactor_position[:, axis], STYLES.get(n, "-"),
                        lw=0.8, label=f"n = {n}",
                    )  # fmt: skip
            ax.set_title(f"({next(letters)}) {name}, ω = {omega[regime]:g} rad/s")
            ax.set_ylabel(f"{name} (m)")
            ax.grid(True, alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    axes[0, 0].legend()
    fig.suptitle("Fig. 8: evolution of the contactor, L = 30 m (FFRF)")
    return fig


def figure_9(result: RunResult) -> Figure:
    """Fig. 9: the contactor's path projected on the X–Z plane, L = 100 m."""
    return contactor_xz(result, f"Fig. 9: contactor X–Z, {_label(result)}")


def figure_10(result: RunResult) -> Figure:
    """Fig. 10: the tether's shape projected on the X–Y plane at the snapshot times."""
    return tether_snapshots(result, f"Fig. 10: tether shape, {_label(result)}")


def omega_one_shapes(result: RunResult) -> Figure:
    """§5, L = 30 m at ω = 1 rad/s: the tether's shapes at the snapshot times."""
    return tether_snapshots(result, f"§5, the 1 rad/s case: tether shape, {_label(result)}")


def twist_start_up(result: RunResult) -> Figure:
    """§5, no figure: the twist of the last section relative to the first (the paper: 0.91° at
    most during the start-up, then a ≈ 0.6° vibration about a stable twisted position)."""
    fig = twist_history(result)
    fig.axes[0].set_title(f"§5: twist, last vs first section, {_label(result)}")
    return fig


def _label(result: RunResult) -> str:
    s = result.scenario
    state = "" if result.status == "completed" else f", {result.status} at {result.t_reached:.4g} s"
    return (
        f"L = {s.tether.length:g} m, n = {s.ffrf.substructures}, "
        f"ω = {s.spin.omega_final:g} rad/s{state}"
    )


@dataclass(frozen=True, kw_only=True)
class Finding:
    """One finding of the paper and what this code measures of it."""

    #: short identifier
    name: str
    #: the paper's statement (§5, restated in MODEL.md §6)
    paper: str
    #: what is measured here, with its unit
    measured: str
    #: the measured value(s)
    value: float | list[float]
    #: True when the measurement agrees with the statement
    holds: bool
    #: the damping law of the runs the verdict rests on ("modal" | "kelvin-voigt" | "none"):
    #: a verdict on growth holds for that law and ζ₁ only (docs/stability.md)
    damping_law: str = ""
    #: ζ₁ of those runs' first global bending mode, one per run (the smaller of the two
    #: planes' ratios of the straight, unspun linearisation, :func:`settether.api.damped_modes`)
    zeta_1: tuple[float, ...] = ()
    #: how the measurement is explained, where the value alone does not say it
    explanation: str = ""
    #: where the stability question is answered for every law, ζ₁ and time span
    see: str = STABILITY_PAGE


def _peak(result: RunResult, axis: int, after: float = 0.0) -> float:
    keep = result.time >= after
    return float(np.max(np.abs(result.contactor_position[keep, axis]), initial=0.0))


#: a run "grows" when its peak radius rises by more than this factor from the second to the last
#: fifth of the run (a bounded quasi-periodic motion varies its peaks by less: set30-super-n6
#: 0.85, set30-super-n3 0.88; the growing set30-super-n1 1.75)
GROWTH = 1.1


def _radius_growth(result: RunResult) -> float:
    """Peak distance of the contactor from the spin axis over the last fifth of the run divided
    by that over the second fifth (> 1: growing; the first fifth holds the start-up)."""
    r = np.hypot(result.contactor_position[:, 0], result.contactor_position[:, 2])
    t, end = result.time, result.time[-1]
    early = (t >= 0.2 * end) & (t < 0.4 * end)
    late = t >= 0.8 * end
    if not early.any() or not late.any() or np.max(r[early]) == 0.0:
        return math.nan  # too few stored steps to tell
    return float(np.max(r[late]) / np.max(r[early]))


def findings(
    fig8: dict[tuple[str, int], RunResult], long: dict[str, RunResult] | None = None
) -> list[Finding]:
    """The paper's findings (MODEL.md §6) measured on the runs of Fig. 8 and, when given, of
    Figs. 9–10 and the ω = 1 rad/s case."""
    out: list[Finding] = []
    sub = [fig8[("sub", n)] for n in (1, 3, 6) if ("sub", n) in fig8]
    peaks = [[_peak(r, 0), _peak(r, 2)] for r in sub]
    out.append(Finding(
        name="sub-bounded", paper="ω = 0.02 rad/s: bounded, under ≈ 8 m in X and ≈ 10 m in Z, "
        "for n = 1, 3, 6", measured="peak |X|, |Z| for n = 1, 3, 6, m",
        value=[v for pair in peaks for v in pair],
        holds=all(x <= 8.0 and z <= 10.0 for x, z in peaks), **_conditions(*sub),
    ))  # fmt: skip
    if ("sub", 1) in fig8 and ("sub", 6) in fig8:
        ranges = [float(np.ptp(fig8[("sub", n)].contactor_position[:, 1])) for n in (1, 6)]
        out.append(Finding(
            name="y-only-nonlinear", paper="ω = 0.02 rad/s: no Y motion of the contactor in the "
            "linear model (n = 1), Y motion in the nonlinear ones", measured="range of Y for "
            "n = 1 and n = 6, m", value=ranges,
            holds=ranges[0] < 1e-3 * ranges[1] and ranges[1] > 0.0,
            **_conditions(fig8[("sub", 1)], fig8[("sub", 6)]),
        ))  # fmt: skip
    if ("super", 1) in fig8:
        growth = _radius_growth(fig8[("super", 1)])
        out.append(Finding(
            name="super-n1-grows", paper="ω = 0.1 rad/s, n = 1 (linear): the displacement grows "
            "without bound (Newton fails near 14 m)",
            measured="peak radius over the last fifth / over the second fifth of the run",
            value=growth, holds=growth > GROWTH, **_conditions(fig8[("super", 1)]),
        ))  # fmt: skip
    if ("super", 6) in fig8:
        r = fig8[("super", 6)]
        x, z = _peak(r, 0), _peak(r, 2)
        out.append(Finding(
            name="super-n6-bounded", paper="ω = 0.1 rad/s, n = 6: bounded under ≈ 5 m (X) and "
            "≈ 3 m (Z)", measured="peak |X|, |Z|, m", value=[x, z],
            holds=x <= 5.0 and z <= 3.0 and r.status == "completed", **_conditions(r),
        ))  # fmt: skip
        twist = np.degrees(r.twist)
        start = float(np.max(np.abs(twist[r.time <= 100.0]), initial=0.0))
        later = twist[r.time > 100.0]
        mean = float(np.mean(later)) if later.size else math.nan
        amplitude = float(np.ptp(later) / 2.0) if later.size else math.nan
        out.append(Finding(
            name="super-n6-twist", paper="peak twist ≈ 0.91° during start-up, then ≈ 0.6° "
            "vibration about a stable twisted position",
            measured="peak |twist| for t ≤ 100 s; mean and half peak-to-peak for t > 100 s, deg",
            value=[start, mean, amplitude],
            holds=abs(start - 0.91) <= 0.2 and abs(amplitude - 0.6) <= 0.2, **_conditions(r),
        ))  # fmt: skip
    if ("super", 3) in fig8 and ("super", 6) in fig8:
        r3, r6 = fig8[("super", 3)], fig8[("super", 6)]
        radius = [float(np.max(np.hypot(r.contactor_position[:, 0], r.contactor_position[:, 2])))
                  for r in (r3, r6)]  # fmt: skip
        out.append(Finding(
            name="super-n3-vs-n6", paper="ω = 0.1 rad/s: n = 3 slightly larger than n = 6",
            measured="peak radius √(X² + Z²) for n = 3, 6, m", value=radius,
            holds=radius[0] > radius[1], **_conditions(r3, r6),
        ))  # fmt: skip
    if long and "fig9" in long:
        r = long["fig9"]
        out.append(Finding(
            name="l100-stops", paper="L = 100 m, ω = 0.4 rad/s: the tether takes its 4th mode "
            "shape, grows, and the integration stops near 450 s",
            measured="time reached, s (the scenario ends at its t_end)", value=r.t_reached,
            holds=r.status == "failed" and 350.0 <= r.t_reached <= 550.0, **_conditions(r),
        ))  # fmt: skip
    if long and "omega1" in long:
        r = long["omega1"]
        growth = _radius_growth(r)
        out.append(Finding(
            name="omega1-unstable", paper="L = 30 m, ω = 1 rad/s: the tether takes its 3rd "
            "mode shape and becomes unstable",
            measured="peak radius over the last fifth / over the second fifth of the run",
            value=growth, holds=r.status == "failed" or growth > GROWTH, **_conditions(r),
        ))  # fmt: skip
    if long and "drag" in long and ("super", 6) in fig8:
        out.extend(drag_findings(fig8[("super", 6)], long["drag"]))
    return out


_ZETA: dict[str, float] = {}


def _conditions(*runs: RunResult) -> dict[str, Any]:
    """``damping_law`` and ``zeta_1`` of the runs a finding rests on (:class:`Finding`)."""
    laws, zetas = set(), []
    for result in runs:
        scenario = result.scenario
        key = study.scenario_hash(scenario)
        if key not in _ZETA:
            rows = api.damped_modes(scenario)
            _ZETA[key] = min(r.damping_ratio for r in rows if r.index == 1 and
                             r.kind in ("bending-x", "bending-z"))  # fmt: skip
        laws.add(scenario.damping.law)
        zetas.append(_ZETA[key])
    return {"damping_law": "/".join(sorted(laws)), "zeta_1": tuple(zetas)}


def drag_findings(without: RunResult, with_drag: RunResult) -> list[Finding]:
    """§5's drag findings: the static deflection qL⁴/8EI under the paper's F, the difference
    the drag makes to the contactor (against "two orders of magnitude less" than that), and
    whether it changes the growth; ``without``/``with_drag``: the same scenario's runs."""
    from settether.stability.record import drag_analysis, static_deflection

    force = with_drag.scenario.drag.force_per_length
    static = static_deflection(with_drag.scenario, force)
    end = float(min(without.time[-1], with_drag.time[-1]))
    windows = ((0.0, 100.0), (end - 100.0, end))
    drag = drag_analysis({"none": without, "paper": with_drag}, windows)
    peak = drag["peak"]["paper"]
    lines = ", ".join(f"{w:+.4f} rad/s ({a:.3g} m)" for w, a in drag["lines"]["paper"])
    growth = [_radius_growth(without), _radius_growth(with_drag)]
    conditions = _conditions(without, with_drag)
    return [
        Finding(
            name="drag-static",
            paper=f"the static deflection under F = {force:g} N/m would "
            f"be ≈ 0.1 m (L = {with_drag.scenario.tether.length:g} m)",
            measured="qL⁴/8EI in the stiff (EI_x) and the soft (EI_z) plane, m",
            value=[static["x"], static["z"]],
            holds=float(f"{static['x']:.1g}") == 0.1,
        ),
        Finding(
            name="drag-small",
            paper="with and without the drag the contactor differs by two "
            "orders of magnitude less than the static deflection",
            measured=f"max |Δ contactor| over {windows[0][0]:g}–{windows[0][1]:g} s and "
            f"{windows[1][0]:g}–{windows[1][1]:g} s, m",
            value=peak,
            holds=max(peak) * ORDERS_LESS <= min(static.values()),
            explanation=f"from {windows[0][1]:g} s to the end the difference holds a steady part "
            f"{drag['forced']['paper']:.3g} m turning with the load (the steady response, of "
            f"the order of qL⁴/8EI) and a rest of rms {drag['residual']['paper']:.3g} m: free "
            f"whirls at co-rotating {lines}, the lowest modes of the spinning tether, "
            "started by the load's sudden onset and left nearly undamped by the small ζ₁; "
            f"their scaling with F and the linear modes: {STABILITY_PAGE} (the drag).",
            **conditions,
        ),  # fmt: skip
        Finding(
            name="drag-stability",
            paper="the drag does not change the stability",
            measured="peak radius over the last fifth / over the second fifth, without and "
            "with the drag",
            value=growth,
            holds=(growth[0] > GROWTH) == (growth[1] > GROWTH),
            **conditions,
        ),  # fmt: skip
    ]


def table_markdown(rows: Sequence[dict[str, Any]]) -> str:
    """Table I (the rows of :func:`table_one`) as a Markdown table."""
    lines = [
        "| L (m) | mode | analytic (rad/s) | FFRF (rad/s) | error | ANCF (rad/s) | error |",
        "|---|---|---|---|---|---|---|",
    ]
    lines += [
        f"| {r['length']:g} | {r['kind']} {r['index']} | {r['analytic']:.6g} | {r['ffrf']:.6g} "
        f"| {r['ffrf_error']:+.2e} | {r['ancf']:.6g} | {r['ancf_error']:+.2e} |"
        for r in rows
    ]
    return "\n".join(lines) + "\n"


def _write_table(rows: list[dict[str, Any]], out: Path) -> None:
    with (out / "table1.csv").open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    (out / "table1.md").write_text(table_markdown(rows))


#: column headings of the findings table by :class:`Finding` field (others: the field's name)
FINDING_HEADINGS = {
    "name": "finding",
    "paper": "the paper",
    "measured": "measured here",
    "value": "value",
    "holds": "holds",
}


def _cell(value: Any) -> str:
    """One table cell: numbers to 4 significant digits, lists joined, None as a dash."""
    if isinstance(value, bool):
        return "yes" if value else "**no**"
    if isinstance(value, int | float):
        return f"{value:.4g}"
    if isinstance(value, list | tuple):
        return ", ".join(_cell(v) for v in value)
    if isinstance(value, dict):
        return "; ".join(f"{k}: {_cell(v)}" for k, v in value.items())
    if value is None:
        return "—"
    return str(value).replace("|", "\\|").replace("\n", " ")


def findings_markdown(items: Sequence[Finding]) -> str:
    """The findings as a Markdown table, one column per field of the findings' class
    (:class:`Finding`: a field added there appears here without change)."""
    names = [f.name for f in fields(items[0] if items else Finding)]
    lines = [
        "| " + " | ".join(FINDING_HEADINGS.get(n, n.replace("_", " ")) for n in names) + " |",
        "|" + "---|" * len(names),
    ]
    lines += ["| " + " | ".join(_cell(getattr(f, n)) for n in names) + " |" for f in items]
    return "\n".join(lines) + "\n"


def _write_findings(items: list[Finding], out: Path) -> None:
    document = json_ready([asdict(f) for f in items])
    (out / "findings.json").write_text(json.dumps(document, indent=1, allow_nan=False) + "\n")
    (out / "findings.md").write_text(findings_markdown(items))


def reproduce(
    out: str | Path = "runs/reproduce",
    *,
    workers: int = 1,
    client: Any = None,
    overrides: Sequence[str] = (),
    long: bool = True,
    table: bool = True,
    on_done: Callable[[dict[str, Any]], None] | None = None,
    record: str | Path | None = None,
) -> dict[str, Path]:
    """Run the paper's cases and write the table, figures and findings (module docstring).

    ``overrides`` (``key=value``) apply to every case (e.g. a shorter ``solver.t_end`` for a
    trial); ``long=False`` leaves out Figs. 9–10 and the ω = 1 rad/s case; ``table=False``
    leaves out Table I; ``record``: a folder (``docs``) that also gets the reproduction record
    (:mod:`settether.record`). Returns the written files by name.
    """
    started = time.perf_counter()
    if record is not None:  # the code that computes the record, before it runs
        from settether.record import provenance, write_record

        origin = provenance(record)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    names = dict(FIGURE_8_CASES)
    extra_overrides: dict[Any, tuple[str, ...]] = {}
    if long:
        names.update(LONG_CASES)
        names["drag"], extra_overrides["drag"] = DRAG_CASE

    def case(key: Any, name: str):
        extra = extra_overrides.get(key, ())
        scenario = api.load(name, [*extra, *overrides])
        return scenario.replace(name=f"{name}-{key}") if extra else scenario

    cases = [case(key, name) for key, name in names.items()]
    rows = study.run_sweep(
        cases, out / "runs", workers=workers, client=client, plots=True, on_done=on_done
    )
    results = {key: load_result(row["directory"]) for key, row in zip(names, rows, strict=True)}
    fig8 = {key: r for key, r in results.items() if isinstance(key, tuple)}
    extra = {key: r for key, r in results.items() if isinstance(key, str)}
    written: dict[str, Path] = {}
    figures = {
        "fig7": figure_7(fig8[("super", 6)]),
        "fig8": figure_8(fig8),
        "twist": twist_start_up(fig8[("super", 6)]),
    }
    if long:
        figures.update(
            fig9=figure_9(extra["fig9"]),
            fig10=figure_10(extra["fig9"]),
            omega1=omega_one_shapes(extra["omega1"]),
        )
    for name, fig in figures.items():
        path = out / f"{name}.png"
        fig.savefig(path, dpi=120)
        written[name] = path
    items = findings(fig8, extra)
    _write_findings(items, out)
    written["findings"] = out / "findings.md"
    rows = table_one(overrides) if table else None
    if rows is not None:
        _write_table(rows, out)
        written["table1"] = out / "table1.md"
    if record is not None:
        written["record"] = write_record(
            record, figures=figures, findings=items, table=rows, runs=results, out=out,
            workers=workers, overrides=overrides, long=long, origin=origin,
            seconds=time.perf_counter() - started,
        )  # fmt: skip
    return written
