"""The output quantities of a run, accumulated step by step (issue 4, MODEL.md §5).

Per stored step: the contactor's centre and its velocity (global, X and Z from the spin axis),
the twist of the last section relative to the first (unwrapped), the kinetic, elastic and
total energy, and the largest constraint residual. Accumulated over *every* step by the
trapezoidal rule, the quadrature of the integrator's own time discretisation:

    D(t)       = ∫ q̇ᵀ C q̇ dt             (dissipated by internal damping, = −∫ q̇ᵀQ_d dt)
    W_drive(t) = ∫ λᵀ Φ_t dt = −∫ λ_driveᵀ ṗ_0 dt   (work of the drive's reactions −Φ_qᵀλ)
    W_ext(t)   = ∫ q̇ᵀ Q_f dt               (work of the drag)

so that the exact solution satisfies T + U + D = E(0) + W_drive + W_ext (Q_v does no work:
the co-rotational inertia force is the exact Lagrangian one, MODEL.md §4).
"""

from __future__ import annotations

import numpy as np

from settether.model.system import TetherSystem
from settether.results import Recorder

__all__ = ["OutputTracker"]


class OutputTracker:
    """Feeds a :class:`~settether.results.Recorder` from the integrator's states.

    Parameters
    ----------
    system
        The tether.
    recorder
        Where stored steps go.
    every
        Store every this many steps (the initial state is always stored).
    snapshot_times
        Times of the centreline snapshots, s; each is taken at the first state within half a
        step of it.
    dt
        The time step, s (for the snapshot window).
    """

    def __init__(
        self,
        *,
        system: TetherSystem,
        recorder: Recorder,
        every: int,
        snapshot_times: tuple[float, ...],
        dt: float,
    ) -> None:
        self.system = system
        self.recorder = recorder
        self.every = every
        self.dt = dt
        self._pending = sorted(snapshot_times)
        self.dissipated = 0.0
        self.drive_work = 0.0
        self.external_work = 0.0
        self._twist = 0.0
        self._raw_twist = 0.0
        self._last: tuple[float, float, float, float] | None = None
        #: step number of the last stored state
        self.stored_step = -1

    def _powers(self, q: np.ndarray, qd: np.ndarray, lam: np.ndarray, t: float):
        s = self.system
        return (
            t,
            s.damping_power(qd),
            s.drive_power(lam, t),
            s.external_power(q, qd, t),
        )

    def start(self, t: float, q: np.ndarray, qd: np.ndarray, lam: np.ndarray) -> None:
        """Observe the initial state (stored, and its snapshots taken)."""
        self._raw_twist = self._twist = self.system.twist(q)
        self._last = self._powers(q, qd, lam, t)
        self.store(0, t, q, qd)
        self._take_snapshots(t, q)

    def advance(
        self, k: int, t: float, q: np.ndarray, qd: np.ndarray, lam: np.ndarray, residual: float
    ) -> None:
        """Observe step k (every step): accumulate the integrals; store when due."""
        now = self._powers(q, qd, lam, t)
        t0, d0, w0, e0 = self._last
        half = 0.5 * (t - t0)
        self.dissipated += half * (d0 + now[1])
        self.drive_work += half * (w0 + now[2])
        self.external_work += half * (e0 + now[3])
        self._last = now
        raw = self.system.twist(q)
        self._twist += float(np.angle(np.exp(1j * (raw - self._raw_twist))))
        self._raw_twist = raw
        if k % self.every == 0:
            self.store(k, t, q, qd, residual)
        self._take_snapshots(t, q)

    def store(
        self, k: int, t: float, q: np.ndarray, qd: np.ndarray, residual: float | None = None
    ) -> None:
        """Store the state of step k (the integrals as accumulated up to it)."""
        s = self.system
        if residual is None:
            residual = float(np.max(np.abs(s.constraints(q, t))))
        kinetic = s.kinetic_energy(q, qd)
        self.recorder.record(
            state=np.concatenate([q, qd]),
            time=t,
            contactor_position=s.contactor_centre(q),
            contactor_velocity=s.contactor_centre(qd),
            twist=self._twist,
            kinetic_energy=kinetic,
            elastic_energy=s.strain_energy(q),
            dissipated_energy=self.dissipated,
            drive_work=self.drive_work,
            external_work=self.external_work,
            constraint_residual=residual,
        )
        self.stored_step = k

    def _take_snapshots(self, t: float, q: np.ndarray) -> None:
        while self._pending and t >= self._pending[0] - 0.5 * self.dt:
            self._pending.pop(0)
            self.recorder.snapshot(t, self.snapshot_points(q))
        if self.recorder.frame_due(t):
            self.recorder.frame(t, self.snapshot_points(q))

    def snapshot_points(self, q: np.ndarray) -> np.ndarray:
        """The centreline, root to tip, (n·(stations − 1) + 1, 3), global, m."""
        points = self.system.centreline(q)
        return np.vstack([points[0], points[1:, 1:].reshape(-1, 3)])
