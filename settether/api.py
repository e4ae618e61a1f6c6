"""The Python API: what the command line does, for scripts and notebooks.

::

    from settether import api

    scenario = api.load("quick", ["solver.t_end=20"])
    result = api.run(scenario, out="runs/quick-20s")       # RunResult, saved with its plots
    result.time, result.contactor_position                 # the histories as arrays
    result.summary()["contactor_max_abs"]
    for row in api.modes(scenario):                        # linear frequencies vs analytic
        print(row.kind, row.index, row.omega, row.omega_analytic)
    api.animate("runs/quick-20s")                          # runs/quick-20s/animation.gif
    api.export("runs/quick-20s")                           # runs/quick-20s/vtk/run.pvd

Both models are reachable: ``model="ffrf"`` (the natural-coordinate substructures, default) or
``model="ancf"`` (the independent reference); ``None`` takes the scenario's ``model`` field.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from settether.analytic import tether_frequencies
from settether.plots import save_plots
from settether.results import RunResult, load_result
from settether.scenario import Scenario, builtin_names, load_scenario, with_overrides

__all__ = [
    "ModeRow",
    "animate",
    "builtin_names",
    "export",
    "for_modes",
    "load",
    "load_result",
    "modes",
    "modes_document",
    "run",
    "save_plots",
    "select_model",
]

#: a run: its result, or the folder (or results.npz) it was saved in
RunLike = RunResult | str | Path

#: modes listed per kind by :func:`modes`
MODES_PER_KIND = {"bending-x": 6, "bending-z": 6, "torsion": 2, "axial": 2}


def load(
    name_or_path: str | Path = "quick", overrides: Mapping[str, str] | Iterable[str] = ()
) -> Scenario:
    """A built-in scenario (by name) or a TOML file, with ``key=value`` overrides applied."""
    scenario = load_scenario(name_or_path)
    overrides = overrides if isinstance(overrides, Mapping) else list(overrides)
    return with_overrides(scenario, overrides) if overrides else scenario


def for_modes(scenario: Scenario, model: str | None = None) -> Scenario:
    """``scenario`` set up for the linear modal analysis of ``model`` (default: its own).

    Damping does not enter the natural frequencies (the linearisation is undamped), so a damping
    law the model does not have (the ANCF reference has no ``modal`` law) becomes ``none``.
    """
    model = model or scenario.model
    if model == "ancf" and scenario.damping.law == "modal":
        scenario = with_overrides(scenario, {"damping.law": "none"})
    return select_model(scenario, model)


def select_model(scenario: Scenario, model: str | None) -> Scenario:
    """The scenario with its ``model`` field set (validated: e.g. the ANCF model refuses the
    modal damping law)."""
    return scenario if model is None or model == scenario.model else scenario.replace(model=model)


def run(
    scenario: Scenario,
    *,
    model: str | None = None,
    progress: Callable[[float, int], None] | None = None,
    out: str | Path | None = None,
    plots: bool = True,
) -> RunResult:
    """Run ``scenario``; with ``out``, stream ``contactor.csv`` there while running, then save
    the results (``results.npz``, ``summary.json``, ``contactor.csv``) and the plots.

    ``progress(t, steps)`` is called as the run advances; a KeyboardInterrupt (raised there or
    by Ctrl-C) ends the run as ``interrupted`` with everything computed so far.
    """
    scenario = select_model(scenario, model)
    if scenario.model == "ffrf":
        from settether.model.run import run as run_model
    else:
        from reference.model import run as run_model
    result = run_model(scenario, progress=progress, stream_directory=out)
    if out is not None:
        result.save(out)
        if plots:
            save_plots(result, out)
    return result


@dataclass(frozen=True, kw_only=True)
class ModeRow:
    """One linear natural frequency next to its analytic value."""

    #: "bending-x" | "bending-z" | "torsion" | "axial"
    kind: str
    #: 1-based index within the kind
    index: int
    #: the model's frequency, rad/s
    omega: float
    #: the analytic clamped-with-tip-body value (:mod:`settether.analytic`), rad/s
    omega_analytic: float

    @property
    def relative_error(self) -> float:
        """ω/ω_analytic − 1."""
        return self.omega / self.omega_analytic - 1.0


def modes(scenario: Scenario, *, model: str | None = None) -> list[ModeRow]:
    """The model's lowest linear natural frequencies (:data:`MODES_PER_KIND` of each kind, or
    as many as the discretisation has) beside the analytic values."""
    scenario = for_modes(scenario, model)
    if scenario.model == "ffrf":
        from settether.model.linear import natural_modes

        found = [(m.kind, m.index, m.omega) for m in natural_modes(scenario)]
    else:
        from reference.model import natural_frequencies

        found = [
            (m["kind"], int(m["index"]), float(m["omega"])) for m in natural_frequencies(scenario)
        ]
    rows = []
    for kind, count in MODES_PER_KIND.items():
        mine = sorted((index, omega) for k, index, omega in found if k == kind)[:count]
        exact = tether_frequencies(scenario, kind, len(mine)) if mine else []
        rows.extend(
            ModeRow(kind=kind, index=index, omega=omega, omega_analytic=float(w))
            for (index, omega), w in zip(mine, exact, strict=True)
        )
    return rows


def modes_document(scenario: Scenario, *, model: str | None = None) -> dict[str, Any]:
    """The ``settether modes --json`` object: {"scenario", "model", "modes": [...]}."""
    scenario = for_modes(scenario, model)
    return {
        "scenario": scenario.name,
        "model": scenario.model,
        "modes": [
            {"kind": r.kind, "index": r.index, "omega": r.omega, "omega_analytic": r.omega_analytic}
            for r in modes(scenario)
        ],
    }


def _result(run: RunLike) -> RunResult:
    from settether.frames import load_run

    return run if isinstance(run, RunResult) else load_run(run)


def _default_out(run: RunLike, name: str) -> Path:
    if isinstance(run, RunResult):
        raise ValueError(f"give out= for a run held in memory (default: RUN_DIR/{name})")
    return Path(run) / name


def animate(
    run: RunLike, out: str | Path | None = None, *, fps: int = 15, duration: float | None = None
) -> Path:
    """Animate a run (:mod:`settether.animate`) into ``out`` (default ``RUN_DIR/animation.gif``;
    ``.mp4`` needs ffmpeg); returns the file."""
    from settether.animate import animate as draw

    out = _default_out(run, "animation.gif") if out is None else out
    return draw(_result(run), out, fps=fps, duration=duration)


def export(run: RunLike, out: str | Path | None = None, *, format: str = "vtk") -> Path:
    """Export a run as a ParaView time series (:mod:`settether.export`) into the folder ``out``
    (default ``RUN_DIR/vtk``); returns the ``.pvd`` file."""
    from settether.export import export as write

    out = _default_out(run, format) if out is None else out
    return write(_result(run), out, format=format)
