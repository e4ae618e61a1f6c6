"""The Python API: load with overrides, run with a progress callback, interrupt, read back."""

import json
from pathlib import Path

import numpy as np
import pytest

from settether import api
from settether.results import load_result
from settether.scenario import ScenarioError

SMALL = ["ffrf.substructures=1", "solver.dt=0.05", "output.every=1"]


def test_load_applies_overrides():
    scenario = api.load("quick", ["spin.omega_final=0.02", "solver.t_end=5"])
    assert scenario.spin.omega_final == 0.02 and scenario.solver.t_end == 5.0
    with pytest.raises(ScenarioError, match="spin.omega_final"):
        api.load("quick", ["spin.omega_final=-1"])


def test_run_reports_progress_and_returns_histories(tmp_path):
    scenario = api.load("quick", [*SMALL, "solver.t_end=0.5"])
    seen = []
    result = api.run(scenario, progress=lambda t, steps: seen.append((t, steps)), plots=False)
    assert result.status == "completed" and result.steps == 10
    assert [s for _, s in seen] == list(range(1, 11))
    assert seen[-1][0] == pytest.approx(0.5)
    assert result.time.shape == (11,) and result.contactor_position.shape == (11, 3)
    # at rest on the stress-free arc: the contactor starts δ₀ = 0.125 L off the axis along X
    x0, y0, z0 = result.contactor_position[0]
    assert x0 == pytest.approx(0.125 * 30.0, rel=1e-3) and z0 == pytest.approx(0.0, abs=1e-9)


def test_interrupted_run_leaves_a_readable_partial_file(tmp_path):
    """A KeyboardInterrupt raised in the progress callback (as Ctrl-C would) stops the run; the
    results written so far are complete and say "interrupted"."""
    scenario = api.load("quick", [*SMALL, "solver.t_end=5.0"])

    def interrupt(t, steps):
        if steps == 7:
            raise KeyboardInterrupt

    out = tmp_path / "partial"
    result = api.run(scenario, progress=interrupt, out=out, plots=False)
    assert result.status == "interrupted" and result.steps == 7
    back = load_result(out)
    assert back.status == "interrupted" and "interrupted" in back.message
    assert back.t_reached == pytest.approx(7 * 0.05)
    np.testing.assert_allclose(back.time[-1], 7 * 0.05)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["steps"] == 7
    rows = (out / "contactor.csv").read_text().splitlines()
    assert len(rows) == 1 + len(back.time)


def test_modes_rows_carry_analytic_values():
    rows = api.modes(api.load("quick", ["ffrf.substructures=1"]))
    by_kind = {}
    for row in rows:
        by_kind.setdefault(row.kind, []).append(row)
    # one substructure: 2 static + 2 dynamic bending dofs per plane, 2 torsion, 2 axial
    assert [len(by_kind[k]) for k in ("bending-x", "bending-z", "torsion", "axial")] == [4, 4, 2, 2]
    first = by_kind["bending-z"][0]
    assert abs(first.relative_error) < 1e-2


def test_the_readme_example_runs(tmp_path, monkeypatch, capsys):
    """The README's Python example, executed as written (in a scratch directory)."""
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    example = readme.split("```python\n", 1)[1].split("```", 1)[0]
    monkeypatch.chdir(tmp_path)
    exec(compile(example, "README.md", "exec"), {})
    assert (tmp_path / "runs" / "readme-example" / "summary.json").exists()
    assert "completed" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: api.load("quick", "solver.t_end=5"), "got str 'solver.t_end=5' (a list of one"),
        (lambda: api.load("quick", [123]), "override 123 is of type int, not a key=value string"),
        (lambda: api.load("quick", 5), "overrides must be a list of key=value strings"),
        (lambda: api.load("quick", {1: 2}), "override key 1 is of type int"),
        (lambda: api.load(3), "api.load: name_or_path must be a scenario name or a path"),
        (lambda: api.run("quick"), "api.run: scenario must be a settether.scenario.Scenario"),
        (lambda: api.modes("quick"), "scenario must be a settether.scenario.Scenario"),
        (lambda: api.load("quick").replace(solver=3), "solver must be a Solver section, got int"),
    ],
)
def test_type_mistakes_raise_type_errors_naming_the_argument(call, message):
    with pytest.raises(TypeError) as info:
        call()
    assert message in str(info.value)
