"""Sweeps: many runs of either model, on local processes or a Dask cluster.

A run is a pure function of its scenario, so a sweep is a list of scenarios and a map. Each
run writes its own directory ``<out>/<name>-<hash>/`` (the hash is of the full scenario), so a
sweep is resumable: a run whose ``summary.json`` says ``completed`` is not run again, and two
sweeps that share a case share its directory. The same function runs on
:class:`concurrent.futures.ProcessPoolExecutor` (one laptop) and on a ``dask.distributed``
client (a cluster: ``pip install 'settether[cluster]'``), which only has to reach the same
file system.

::

    from settether import study
    from settether.scenario import load_scenario

    cases = study.grid(load_scenario("set30-super-n3"),
                       {"spin.omega_final": [0.05, 0.1, 0.2], "ffrf.substructures": [3, 6]})
    rows = study.run_sweep(cases, "runs/sweep", workers=2)   # or client=dask_client
"""

from __future__ import annotations

import hashlib
import itertools
import json
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor
from pathlib import Path
from typing import Any

from settether.scenario import Scenario, ScenarioError, scenario_from_dict, with_overrides

__all__ = ["grid", "parse_grid", "run_directory", "run_one", "run_sweep", "scenario_hash"]


def scenario_hash(scenario: Scenario) -> str:
    """A short stable hash of the full scenario (12 hex digits)."""
    text = json.dumps(scenario.to_dict(), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def run_directory(root: str | Path, scenario: Scenario) -> Path:
    """Where the run of ``scenario`` lives under a sweep's ``root``."""
    return Path(root) / f"{scenario.name}-{scenario_hash(scenario)}"


def grid(base: Scenario, axes: Mapping[str, Sequence[Any]]) -> list[Scenario]:
    """The Cartesian product of override values on ``base`` (dotted keys), validated.

    Each case is named ``<base>__key=value__…`` after the values that vary.
    """
    keys = list(axes)
    for key in keys:
        if len(axes[key]) == 0:
            raise ScenarioError(f"sweep axis {key!r} has no values")
    cases = []
    for values in itertools.product(*(axes[k] for k in keys)):
        assignments = {k: _toml_literal(v) for k, v in zip(keys, values, strict=True)}
        label = "__".join(f"{k}={v}" for k, v in zip(keys, values, strict=True))
        case = with_overrides(base, assignments)
        cases.append(case.replace(name=f"{base.name}__{label}" if label else base.name))
    return cases


def parse_grid(items: Iterable[str]) -> dict[str, list[Any]]:
    """``key=v1,v2,…`` strings (the command line's ``--grid``) as sweep axes."""
    import tomllib

    axes: dict[str, list[Any]] = {}
    for item in items:
        key, sep, values = item.partition("=")
        if not sep or not key.strip() or not values.strip():
            raise ScenarioError(f"--grid {item!r} is not of the form key=value1,value2,...")
        parsed = []
        for text in values.split(","):
            try:
                parsed.append(tomllib.loads(f"v = {text.strip()}")["v"])
            except tomllib.TOMLDecodeError:
                parsed.append(text.strip())
        axes[key.strip()] = parsed
    return axes


def _toml_literal(value: Any) -> str:
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value)


def run_one(scenario_dict: Mapping[str, Any], root: str, plots: bool = False) -> dict[str, Any]:
    """Run one case (a plain dict, so it pickles to any worker) unless its directory already
    holds a completed run; return its summary with ``directory`` and ``skipped`` added."""
    from settether import api

    scenario = scenario_from_dict(scenario_dict)
    directory = run_directory(root, scenario)
    summary_path = directory / "summary.json"
    if summary_path.exists():
        summary = json.loads(summary_path.read_text())
        if summary.get("status") == "completed":
            return {**summary, "directory": str(directory), "skipped": True}
    result = api.run(scenario, out=directory, plots=plots)
    return {**result.summary(), "directory": str(directory), "skipped": False}


def run_sweep(
    scenarios: Sequence[Scenario],
    root: str | Path,
    *,
    workers: int = 1,
    client: Any = None,
    plots: bool = False,
    on_done: Callable[[dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Run every scenario; return their summaries in input order.

    ``client``: a ``dask.distributed.Client`` (runs go to its workers); otherwise ``workers``
    local processes (1: in this process). ``on_done(summary)`` is called as each run ends.
    A run that fails still yields its summary (``status`` says how it ended).
    """
    root = str(root)
    Path(root).mkdir(parents=True, exist_ok=True)
    payloads = [s.to_dict() for s in scenarios]
    if client is not None:
        from dask.distributed import as_completed

        futures = [client.submit(run_one, p, root, plots, pure=False) for p in payloads]
        index = {f.key: i for i, f in enumerate(futures)}
        rows: list[dict[str, Any] | None] = [None] * len(futures)
        for future in as_completed(futures):
            rows[index[future.key]] = _finish(future.result(), on_done)
        return [r for r in rows if r is not None]
    if workers <= 1:
        return [_finish(run_one(p, root, plots), on_done) for p in payloads]
    with ProcessPoolExecutor(max_workers=workers) as pool:
        return _map_executor(pool, payloads, root, plots, on_done)


def _map_executor(
    pool: Executor,
    payloads: list[dict[str, Any]],
    root: str,
    plots: bool,
    on_done: Callable[[dict[str, Any]], None] | None,
) -> list[dict[str, Any]]:
    from concurrent.futures import as_completed

    futures = {pool.submit(run_one, p, root, plots): i for i, p in enumerate(payloads)}
    rows: list[dict[str, Any] | None] = [None] * len(futures)
    for future in as_completed(futures):
        rows[futures[future]] = _finish(future.result(), on_done)
    return [r for r in rows if r is not None]


def _finish(
    summary: dict[str, Any], on_done: Callable[[dict[str, Any]], None] | None
) -> dict[str, Any]:
    if on_done is not None:
        on_done(summary)
    return summary
