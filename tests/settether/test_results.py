"""The shared results format: recording, saving, loading, summary, energy balance."""

import csv
import json

import numpy as np
import pytest

from settether.results import HISTORIES, Recorder, RunResult, load_result
from settether.scenario import load_scenario

SCENARIO = load_scenario("quick")


def _record(rec: Recorder, t: float, *, E0: float = 5.0) -> None:
    """A synthetic run whose energy balance closes exactly: E = E0 + W − D."""
    W, D = 0.3 * t, 0.1 * t
    rec.record(
        time=t,
        contactor_position=[np.sin(t), 30.0 - 0.01 * t, np.cos(t)],
        contactor_velocity=[np.cos(t), -0.01, -np.sin(t)],
        twist=0.01 * np.sin(t),
        kinetic_energy=E0 / 2 + W - D,
        elastic_energy=E0 / 2,
        dissipated_energy=D,
        drive_work=W,
        external_work=0.0,
        constraint_residual=1e-11,
        state=np.full(4, t),
    )


def _result(rec: Recorder, status: str = "completed") -> RunResult:
    return rec.result(
        scenario=SCENARIO,
        model="ffrf",
        status=status,
        message="",
        t_reached=2.0,
        steps=3,
        wall_seconds=0.5,
        statistics={"newton_iterations": 7},
    )


def test_save_load_round_trip(tmp_path):
    rec = Recorder()
    for t in (0.0, 1.0, 2.0):
        _record(rec, t)
    rec.snapshot(1.0, np.ones((5, 3)))
    result = _result(rec)
    result.save(tmp_path)
    back = load_result(tmp_path)
    assert back.scenario == SCENARIO and back.model == "ffrf" and back.status == "completed"
    for name in HISTORIES:
        np.testing.assert_array_equal(getattr(back, name), getattr(result, name))
    np.testing.assert_array_equal(back.states, result.states)
    np.testing.assert_array_equal(back.snapshots, np.ones((1, 5, 3)))
    assert back.versions["numpy"] == np.__version__


def test_summary_interface(tmp_path):
    rec = Recorder()
    for t in (0.0, 1.0, 2.0):
        _record(rec, t)
    _result(rec).save(tmp_path)
    summary = json.loads((tmp_path / "summary.json").read_text())
    for key in (
        "status",
        "message",
        "t_end",
        "t_reached",
        "steps",
        "wall_seconds",
        "twist_max_deg",
        "max_constraint_residual",
        "energy_balance_error",
    ):
        assert key in summary
    assert summary["contactor_max_abs"]["x"] == pytest.approx(np.sin(2.0))
    assert summary["contactor_final"]["z"] == pytest.approx(np.cos(2.0))
    assert summary["twist_max_deg"] == pytest.approx(np.degrees(0.01 * np.sin(2.0)))
    assert summary["energy_balance_error"] == pytest.approx(0.0, abs=1e-15)
    rows = list(csv.reader(open(tmp_path / "contactor.csv")))
    assert rows[0] == ["t", "x", "y", "z"] and len(rows) == 4


def test_energy_balance_error_detects_a_leak():
    rec = Recorder()
    for t in (0.0, 1.0):
        _record(rec, t)
    leaky = _result(rec)
    rows = {name: getattr(leaky, name) for name in HISTORIES}
    rows["kinetic_energy"] = rows["kinetic_energy"] + np.array([0.0, 0.5])
    fields = {
        k: getattr(leaky, k)
        for k in ("scenario", "model", "status", "message", "t_reached", "steps", "wall_seconds")
    }
    leaked = RunResult(**fields, **rows)
    # residual 0.5 J against the largest energy level, E(1) + 0.5 = 5.7 J
    assert leaked.energy_balance_error == pytest.approx(0.5 / 5.7)


def test_streamed_contactor_survives_without_close(tmp_path):
    """A killed run leaves its contactor path: rows are flushed as they are recorded."""
    rec = Recorder(stream_directory=tmp_path)
    for t in (0.0, 1.0):
        _record(rec, t)
    rows = list(csv.reader(open(tmp_path / "contactor.csv")))
    assert len(rows) == 3 and float(rows[2][0]) == 1.0
    rec.close()
    rec.close()


def test_partial_and_empty_results_are_valid(tmp_path):
    result = _result(Recorder(), status="interrupted")
    result.save(tmp_path)
    back = load_result(tmp_path / "results.npz")
    assert back.status == "interrupted" and len(back.time) == 0
    assert back.summary()["energy_balance_error"] == 0.0


def test_rejects_bad_status_and_shapes():
    rec = Recorder()
    _record(rec, 0.0)
    with pytest.raises(ValueError, match="status 'done'"):
        _result(rec, status="done")
    with pytest.raises(KeyError, match="missing"):
        rec.record(time=1.0)


def test_a_row_interrupted_mid_record_is_dropped():
    """Ctrl-C inside record(): the result keeps only complete rows."""
    rec = Recorder()
    _record(rec, 0.0)
    _record(rec, 1.0)
    rec._rows["time"].append(2.0)  # the interrupt landed after the first history of row 3
    result = _result(rec)
    assert len(result.time) == 2 and result.states.shape == (2, 4)


def test_frames_are_taken_at_the_first_step_within_half_a_step_of_each_interval(tmp_path):
    """Frames every 0.5 s from steps of 0.2 s: at 0, 0.4 (within 0.1 of 0.5), 1.0, 1.4, 2.0."""
    rec = Recorder(frame_interval=0.5, dt=0.2)
    for k in range(11):
        t = 0.2 * k
        if rec.frame_due(t):
            rec.frame(t, np.full((4, 3), t))
        _record(rec, t)
    result = _result(rec)
    np.testing.assert_allclose(result.frame_times, [0.0, 0.4, 1.0, 1.4, 2.0])
    assert result.frames.shape == (5, 4, 3)
    np.testing.assert_array_equal(result.frames[:, 0, 0], result.frame_times)
    back = load_result(result.save(tmp_path))
    np.testing.assert_array_equal(back.frame_times, result.frame_times)
    np.testing.assert_array_equal(back.frames, result.frames)


def test_no_frames_without_an_interval():
    rec = Recorder()
    assert not rec.frame_due(0.0)
    assert _result(rec).frames.shape == (0, 0, 3)
