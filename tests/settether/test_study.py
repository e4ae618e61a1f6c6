"""Sweeps: grids of validated scenarios, resumable run directories, local and Dask execution."""

import json

import pytest

from settether import study
from settether.scenario import ScenarioError, load_scenario

#: a tiny run: one substructure, one second of spin-up
TINY = ["ffrf.substructures=1", "solver.t_end=1.0", "solver.dt=0.1", "output.every=5"]


def _base():
    from settether.scenario import with_overrides

    return with_overrides(load_scenario("quick"), TINY)


def test_grid_is_the_product_of_validated_overrides():
    cases = study.grid(_base(), {"spin.omega_final": [0.05, 0.1], "ffrf.substructures": [1, 2]})
    assert len(cases) == 4
    assert {(c.spin.omega_final, c.ffrf.substructures) for c in cases} == {
        (0.05, 1),
        (0.05, 2),
        (0.1, 1),
        (0.1, 2),
    }
    assert cases[0].name == "quick__spin.omega_final=0.05__ffrf.substructures=1"
    assert len({study.scenario_hash(c) for c in cases}) == 4
    with pytest.raises(ScenarioError, match="ffrf.substructures = 0 is out of range"):
        study.grid(_base(), {"ffrf.substructures": [0]})
    with pytest.raises(ScenarioError, match="has no values"):
        study.grid(_base(), {"spin.omega_final": []})


def test_parse_grid():
    assert study.parse_grid(["spin.omega_final=0.05,0.1", "spin.profile=linear,smooth"]) == {
        "spin.omega_final": [0.05, 0.1],
        "spin.profile": ["linear", "smooth"],
    }
    with pytest.raises(ScenarioError, match="key=value1,value2"):
        study.parse_grid(["spin.omega_final"])


def test_sweep_runs_resumes_and_matches_a_single_run(tmp_path):
    cases = study.grid(_base(), {"spin.omega_final": [0.05, 0.1]})
    done = []
    rows = study.run_sweep(cases, tmp_path, workers=2, on_done=done.append)
    assert [r["status"] for r in rows] == ["completed", "completed"]
    assert [r["skipped"] for r in rows] == [False, False] and len(done) == 2
    for case, row in zip(cases, rows, strict=True):
        saved = json.loads((study.run_directory(tmp_path, case) / "summary.json").read_text())
        assert saved["contactor_final"] == row["contactor_final"]
    # a run is a pure function of its scenario: the same case run alone gives the same numbers
    from settether import api

    alone = api.run(cases[1]).summary()
    assert alone["contactor_final"] == rows[1]["contactor_final"]
    again = study.run_sweep(cases, tmp_path, workers=1)
    assert [r["skipped"] for r in again] == [True, True]
    assert again[1]["contactor_final"] == rows[1]["contactor_final"]


def test_sweep_on_a_dask_cluster(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    cases = study.grid(_base(), {"spin.omega_final": [0.05]})
    with distributed.Client(processes=False, n_workers=1, threads_per_worker=1) as client:
        rows = study.run_sweep(cases, tmp_path, client=client)
    local = study.run_one(cases[0].to_dict(), str(tmp_path / "local"))
    assert rows[0]["status"] == "completed"
    assert rows[0]["contactor_final"] == local["contactor_final"]


def test_a_case_is_shared_between_sweeps_and_listed_once(tmp_path):
    # 0.1 and 1e-1 are one case; the second sweep names it differently but finds its run
    once = study.grid(_base(), {"spin.omega_final": [0.1, 1e-1]})
    assert len(once) == 1
    (first,) = study.run_sweep(once, tmp_path)
    renamed = study.grid(_base(), {"spin.omega_final": [0.1], "ffrf.substructures": [1]})
    (second,) = study.run_sweep(renamed, tmp_path)
    assert second["skipped"] and second["directory"] == first["directory"]
    assert study.scenario_hash(once[0]) == study.scenario_hash(renamed[0])


def test_an_interrupted_sweep_keeps_what_it_finished_and_raises(tmp_path, monkeypatch):
    """Ctrl-C in the second case: the first case's summary is in the index, the second case's
    partial run is on disk as "interrupted", the third is never started."""
    from settether import api

    real_run = api.run
    calls = []

    def interrupted_second(scenario, **kwargs):
        calls.append(scenario.name)

        def progress(t, steps):
            if len(calls) == 2 and steps == 3:
                raise KeyboardInterrupt

        return real_run(scenario, progress=progress, **kwargs)

    monkeypatch.setattr(api, "run", interrupted_second)
    cases = study.grid(_base(), {"spin.omega_final": [0.05, 0.1, 0.15]})
    with pytest.raises(KeyboardInterrupt):
        study.run_sweep(cases, tmp_path)
    assert len(calls) == 2
    index = json.loads((tmp_path / study.INDEX).read_text())["cases"]
    assert [row["status"] for row in index] == ["completed"]
    partial = study.run_directory(tmp_path, cases[1]) / "summary.json"
    assert json.loads(partial.read_text())["status"] == "interrupted"
