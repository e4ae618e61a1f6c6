"""Error-controlled steps of the ALi3-P trapezoidal rule (MODEL.md §5), built on
:func:`~.ali3p.step`.

Local error estimate (Zienkiewicz & Xie, Earthquake Eng. Struct. Dyn. 20 (1991) 871–887): the
Newmark rule with β = ¼, γ = ½, which the trapezoidal rule of :mod:`~.ali3p` is, leaves a local
position error (β − 1/6) Δt³ q⃛ + O(Δt⁴); with q⃛ ≈ (q̈_{n+1} − q̈_n)/Δt it is

    e_{n+1} ≈ (Δt²/12) (q̈_{n+1} − q̈_n),

measured as ε = max_i |s_i e_i| with the weights s = ``StepControl.scale`` (units of the
tolerance per unit of each coordinate: a system whose coordinates mix lengths with unit vectors
or angles gives 1 for the lengths and 0 or a length for the others, so that ε is in metres).
On a constrained system the estimate also holds the part of q⃛ normal to the constraint
manifold, in which a step on the manifold does not err: it over-estimates (1.72 times the true
local error as Δt → 0 on the parallelogram four-bar of the tests).

Controller (Hairer, Nørsett & Wanner, Solving Ordinary Differential Equations I, 2nd ed., §II.4):
a step is accepted when ε ≤ tol; the next step size is Δt · min(g, max(s, κ (tol/ε)^{1/3}))
(e = O(Δt³)), bounded by [Δt_min, Δt_max]. A rejected step is retried from the same state at
that smaller size; a step Newton cannot complete (:class:`~.results.ConvergenceError`) at
``newton_shrink`` × Δt. Below Δt_min the run fails.

Stops: the steps land exactly on every stop time and on t_end (the output grid, snapshot and
frame times of a run). The interval to the next stop is divided into the fewest equal steps
not longer than the proposed Δt, so that a steady run repeats one step size (the factorisation
is kept for the same step size, :meth:`~.tangent.Tangent.built_for`), and no step is shorter
than Δt_min/2 (stops closer than Δt_min to the previous one are dropped).

Per step size: a step of size Δt takes ``options.at_step(Δt)``, the scaled penalty (Δt²/4) α
and the tolerances of q̇, q̈ per Δt kept at those of ``options.dt``. With α fixed instead, the
penalty forces α Φ at a predictor off the constraint manifold grow like Δt² relative to the
mass, and their curvature, which the tangent leaves out (:mod:`~.ali3p`), stalls Newton: on
set30-super-n6 at Δt = 0.5 s the second correction was as large as the first (2e-5 m) and a
step took 5–13 iterations and 3–8 factorisations; with (Δt²/4) α kept, 2.1 and 1.04 (Δt ≈
0.25 s, 100 s). Newton's position tolerance is raised to ``newton_share`` × the local
tolerance (the scenario's 3e-10 m, made for refinement studies, left 4.7 iterations per step).

Step-size changes: the trapezoidal rule (ρ∞ = 1) keeps the modes a step does not resolve
nearly undamped, and each change of Δt excites them (the quasi-static response of a stiff
mode carries a Δt-dependent error that is left behind as a free oscillation when Δt changes).
The controller therefore holds Δt until a step is rejected or the error allows growth by
``hold``. On set30-super-n6 such ringing of the sections' rotation about the tether axis
(invisible to an estimate on the points) degrades Newton's predictor to 4.6 iterations and 2.7
factorisations per step at 3e-6 m over 1500 s; at 1e-6 m it stays at 2.05 and 1.01 over
1500 s but rises to 4.05 and 2.31 over 20,000 s; at 4e-7 m 2.03 and 1.00 over 20,000 s. A fixed
Δt = 0.25 s taken through this path from t = 20 s stayed at 2.0 and 1.0 for 900 s, which points
to the changes of Δt as what excites the ringing.

Predictor: Newton starts from the trapezoidal rule's own solution for an acceleration
extrapolated linearly from the last two accepted steps,

    q̈ᵖ_{n+1} = q̈_n + Δt q⃛_n,   q⃛_n = (q̈_n − q̈_{n−1})/Δt_{n−1},
    qᵖ_{n+1} = q_n + Δt q̇_n + (Δt²/4)(q̈_n + q̈ᵖ_{n+1}),

whose error is O(Δt⁴), against O(Δt³) for the Taylor predictor q_n + Δt q̇_n + (Δt²/2) q̈_n
that the first step uses (the two differ by (Δt³/4) q⃛, three times the error estimate). On
set30-super-n6 at Δt = 0.2 s it starts Newton 5–10 times closer (5e-7 to 1e-6 m against
2e-6 to 6e-6 m).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, replace

import numpy as np

from settether.integrator.ali3p import Observer, step_with_powers
from settether.integrator.linalg import max_abs
from settether.integrator.options import SAME_STEP, Ali3pOptions
from settether.integrator.results import (
    ConvergenceError,
    IntegrationResult,
    RunStatistics,
    StepChunk,
    StepReport,
    StepState,
)
from settether.integrator.system import ConstrainedSystem
from settether.integrator.tangent import Tangent

__all__ = ["StepControl", "integrate_adaptive", "local_error", "stop_times"]


@dataclass(frozen=True, kw_only=True, eq=False)
class StepControl:
    """Tolerance, bounds and factors of the step-size controller (module docstring)."""

    #: local error allowed per step, units of the measured coordinates (m for a tether)
    tolerance: float
    #: s (n_q,): the weight of each coordinate's local error, units of the tolerance per unit
    #: of the coordinate (0: not measured); None: 1 for every coordinate
    scale: np.ndarray | None = None
    #: size of the first step, s
    dt_initial: float
    #: smallest step size the controller chooses, s (a step that lands on a stop may be down
    #: to half of it)
    dt_min: float
    #: largest step size, s
    dt_max: float = math.inf
    #: κ: the next step aims at this fraction of the tolerance
    safety: float = 0.9
    #: g: the next step is at most this many times the last
    max_growth: float = 2.0
    #: s: a step is never shrunk by more than this factor
    max_shrink: float = 0.2
    #: the step size is kept until a step is rejected or the controller's factor reaches this:
    #: every change of Δt kicks the modes the trapezoidal rule does not resolve (ρ∞ = 1)
    hold: float = 1.5
    #: a step Newton could not complete is retried at this factor of its size
    newton_shrink: float = 0.5
    #: Newton's position tolerance is raised to this fraction of ``tolerance`` (when larger
    #: than the options'): its stopping error then stays far below the local error allowed,
    #: and a large step is not held to a tolerance made for the smallest ones (measured on
    #: set30-super-n6 over 100 s at 1e-5 m, Δt ≈ 0.25 s: 2.1 iterations per step at shares 1e-2
    #: and 1e-3, 4.7 at the scenario's 3e-10 m)
    newton_share: float = 1e-2

    def __post_init__(self) -> None:
        if self.scale is not None:
            scale = np.array(self.scale, dtype=float)
            if scale.ndim != 1 or not np.all(scale >= 0.0):
                raise ValueError("scale must be a 1-D array of non-negative weights")
            scale.setflags(write=False)
            object.__setattr__(self, "scale", scale)
        for name in ("tolerance", "dt_initial", "dt_min"):
            value = getattr(self, name)
            if not (value > 0.0 and math.isfinite(value)):
                raise ValueError(f"{name} must be positive and finite, got {value!r}")
        if not self.dt_min <= self.dt_initial <= self.dt_max:
            raise ValueError(
                f"need dt_min <= dt_initial <= dt_max, got {self.dt_min!r}, "
                f"{self.dt_initial!r}, {self.dt_max!r}"
            )
        if not 0.0 < self.safety < 1.0:
            raise ValueError(f"safety must be in (0, 1), got {self.safety!r}")
        if not self.max_growth > 1.0:
            raise ValueError(f"max_growth must exceed 1, got {self.max_growth!r}")
        if not 1.0 <= self.hold <= self.max_growth:
            raise ValueError(f"hold must be in [1, max_growth], got {self.hold!r}")
        for name in ("max_shrink", "newton_shrink", "newton_share"):
            if not 0.0 < getattr(self, name) < 1.0:
                raise ValueError(f"{name} must be in (0, 1), got {getattr(self, name)!r}")

    def factor(self, ratio: float) -> float:
        """The step-size factor κ (tol/ε)^{1/3}, limited to [s, g], for ratio = ε/tol."""
        if ratio <= 0.0:
            return self.max_growth
        return min(self.max_growth, max(self.max_shrink, self.safety * ratio ** (-1.0 / 3.0)))


def local_error(start: StepState, end: StepState, scale: np.ndarray | None = None) -> float:
    """The Zienkiewicz–Xie estimate max|s ⊙ (Δt²/12)(q̈_{n+1} − q̈_n)| of the step start → end
    with the weights s = ``scale`` (1 when None), units of the tolerance."""
    dt = end.t - start.t
    change = end.qdd - start.qdd
    if scale is not None:
        change = scale * change
    return dt * dt / 12.0 * max_abs(change)


def stop_times(times: Iterable[float], t0: float, t_end: float, spacing: float) -> np.ndarray:
    """The times in (t0, t_end) in increasing order, each at least ``spacing`` after the one
    kept before it (and t0) and before t_end, followed by t_end; s."""
    kept: list[float] = []
    last = t0
    for t in sorted(float(t) for t in times):
        if t - last >= spacing and t_end - t >= spacing:
            kept.append(t)
            last = t
    return np.array([*kept, float(t_end)])


def _step_toward(t: float, stop: float, proposal: float) -> tuple[float, bool]:
    """(Δt, lands): the first of the fewest equal steps from t to ``stop`` no longer than
    ``proposal``; when it is the last, Δt is nudged so that t + Δt == stop exactly."""
    remaining = stop - t
    pieces = max(1, math.ceil(remaining / proposal * (1.0 - SAME_STEP)))
    if pieces > 1:
        return remaining / pieces, False
    dt = remaining
    while t + dt < stop:
        dt = math.nextafter(dt, math.inf)
    while t + dt > stop:
        dt = math.nextafter(dt, 0.0)
    return dt, True


def _predictor(state: StepState, dt: float, jerk: np.ndarray | None) -> np.ndarray | None:
    """qᵖ_{n+1} of the module docstring; None (the Taylor predictor) without a q⃛ estimate."""
    if jerk is None:
        return None
    return state.q + dt * state.qd + (0.25 * dt * dt) * (2.0 * state.qdd + dt * jerk)


def integrate_adaptive(
    system: ConstrainedSystem,
    initial: StepState,
    t_end: float,
    options: Ali3pOptions,
    control: StepControl,
    *,
    stops: Iterable[float] = (),
    observer: Observer | None = None,
    accepted: Callable[[StepState], None] | None = None,
    record_stops: bool = True,
    chunk_observer: Callable[[int, StepChunk, int], None] | None = None,
) -> IntegrationResult:
    """Advance from ``initial`` to exactly ``t_end`` with error-controlled steps.

    Parameters
    ----------
    system
        the constrained system (eq. 23).
    initial
        the starting state, usually :func:`~.ali3p.consistent_initial_state`.
    t_end
        the end time, s (> initial.t).
    options
        penalty, tolerances and Newton policy at the step size ``options.dt``; a step of size
        Δt takes ``options.at_step(Δt)`` (the scaled penalty and the tolerances of q̇, q̈ per
        Δt kept), Newton's position tolerance raised by ``control.newton_share``.
    control
        tolerance and bounds of the step size.
    stops
        times the steps land on exactly, s (those closer than ``control.dt_min`` to the
        previous one or to t_end are dropped: :func:`stop_times`).
    observer
        called as ``observer(k, state, report)`` after every accepted step k = 1, 2, …;
        ``report`` sums the step's work with that of the attempts rejected before it.
    accepted
        called as ``accepted(state)`` with every accepted state, before the observer.
    record_stops
        keep the states at the stops in the histories (else only the initial and the last).
    chunk_observer
        when given and the system has a compiled step, called as ``chunk_observer(k, chunk,
        0)`` after every accepted step k with its one-step :class:`~.results.StepChunk` (its
        state and the powers of its energy balance, from the step's compiled call) *in place
        of* ``accepted`` and ``observer`` (:func:`~.ali3p.integrate`'s chunks).

    Returns
    -------
    IntegrationResult
        as :func:`~.ali3p.integrate`; its statistics carry the step sizes, the local error
        estimates and the rejected attempts of every accepted step. ``"failed"`` when a step
        is rejected at Δt_min (its error or Newton).
    """
    if not t_end > initial.t:
        raise ValueError(f"t_end = {t_end} must be after the initial time {initial.t}")
    targets = stop_times(stops, initial.t, t_end, control.dt_min)
    newton_tol = max(options.position_tol, control.newton_share * control.tolerance)
    options = replace(options, position_tol=newton_tol)
    rows: list[StepState] = [initial]
    columns: dict[str, list] = {name: [] for name in _STATS}
    tangent = Tangent()
    state, jerk = initial, None
    proposal = min(control.dt_initial, control.dt_max)
    status, failure = "completed", None
    completed = 0
    started = time.perf_counter()
    try:
        for stop in targets:
            lands = False
            while not lands:
                state, jerk, proposal, lands, row = _accepted_step(
                    system, state, jerk, stop, proposal, options, control, tangent
                )
                completed += 1
                chunk = row.pop("chunk")
                for name, value in row.items():
                    columns[name].append(value)
                if chunk_observer is not None and chunk is not None:
                    chunk_observer(completed, chunk, 0)
                    continue
                if accepted is not None:
                    accepted(state)
                if observer is not None:
                    observer(completed, state, row["report"])
            if record_stops:
                rows.append(state)
    except ConvergenceError as error:
        status, failure = "failed", error.at_time(state.t)
    except KeyboardInterrupt:
        status = "interrupted"
    wall_time = time.perf_counter() - started
    if rows[-1] is not state:
        rows.append(state)
    reports = columns["report"]
    stats = RunStatistics(
        **{
            name: np.array([getattr(r, name) for r in reports], dtype=kind)
            for name, kind in _REPORT_STATS.items()
        },
        wall_time=wall_time,
        step_sizes=np.array(columns["dt"], dtype=float),
        local_errors=np.array(columns["error"], dtype=float),
        rejected_error=np.array(columns["rejected_error"], dtype=np.int64),
        rejected_newton=np.array(columns["rejected_newton"], dtype=np.int64),
    )
    return IntegrationResult(
        t=np.array([s.t for s in rows]),
        q=np.array([s.q for s in rows]),
        qd=np.array([s.qd for s in rows]),
        qdd=np.array([s.qdd for s in rows]),
        lam=np.array([s.lam for s in rows]),
        final=state,
        status=status,
        failure=failure,
        stats=stats,
    )


def _accepted_step(
    system: ConstrainedSystem,
    state: StepState,
    jerk: np.ndarray | None,
    stop: float,
    proposal: float,
    options: Ali3pOptions,
    control: StepControl,
    tangent: Tangent,
):
    """One accepted step toward ``stop``, retried at smaller sizes while rejected.

    Returns (state, q⃛ estimate, next proposal, whether it landed on ``stop``, its row of
    statistics). Raises the last :class:`ConvergenceError` when a step at Δt_min is rejected.
    """
    wasted = {"iterations": 0, "factorisations": 0, "projection_iterations": 0}
    rejected = {"rejected_error": 0, "rejected_newton": 0}
    while True:
        dt, lands = _step_toward(state.t, stop, proposal)
        at_floor = proposal <= control.dt_min
        factorisations = tangent.factorisations
        try:
            end, report, chunk = step_with_powers(
                system, state, dt, options.at_step(dt), tangent,
                predictor=_predictor(state, dt, jerk),
            )  # fmt: skip
        except ConvergenceError as failure:
            if at_floor:
                raise
            # a stalled projection leaves its multipliers behind: no warm start from them
            tangent.forget_projections()
            tangent.invalidate()
            wasted["iterations"] += failure.iterations
            wasted["factorisations"] += tangent.factorisations - factorisations
            rejected["rejected_newton"] += 1
            proposal = max(control.dt_min, control.newton_shrink * dt)
            continue
        error = local_error(state, end, control.scale)
        ratio = error / control.tolerance
        factor = control.factor(ratio)
        if ratio <= 1.0:
            break
        if at_floor:
            raise ConvergenceError(
                t=state.t,
                t_failed=state.t,
                dt=dt,
                reason=(
                    f"local error {error:.3g} above the tolerance {control.tolerance:.3g} "
                    f"at the smallest step dt_min = {control.dt_min:.3g} s"
                ),
                iterations=report.iterations,
                position_change=math.nan,
                constraint_residual=report.constraint_residual,
            )
        for name in wasted:
            wasted[name] += getattr(report, name)
        rejected["rejected_error"] += 1
        proposal = max(control.dt_min, factor * dt)
    total = StepReport(
        iterations=report.iterations + wasted["iterations"],
        factorisations=report.factorisations + wasted["factorisations"],
        projection_iterations=report.projection_iterations + wasted["projection_iterations"],
        halvings=0,
        constraint_residual=report.constraint_residual,
        velocity_residual=report.velocity_residual,
        acceleration_residual=report.acceleration_residual,
    )
    if factor >= control.hold and factor * dt > proposal:
        proposal = min(control.dt_max, factor * dt)
    row = {"report": total, "dt": dt, "error": error, **rejected, "chunk": chunk}
    return end, (end.qdd - state.qdd) / dt, proposal, lands, row


#: RunStatistics arrays taken from the steps' reports, and their dtypes
_REPORT_STATS = {
    "iterations": np.int64,
    "factorisations": np.int64,
    "projection_iterations": np.int64,
    "halvings": np.int64,
    "constraint_residual": float,
    "velocity_residual": float,
    "acceleration_residual": float,
}
#: the per-step columns collected
_STATS = ("report", "dt", "error", "rejected_error", "rejected_newton")
