"""The reproduction record: a committed page of the paper's §5 as this code computes it.

``settether reproduce --record docs [--workers N]`` runs :func:`settether.reproduce.reproduce`
and then writes, through :func:`write_record`:

- ``docs/reproduction.md``: which commit and which software versions produced it, how long it
  took, the runs (scenario, n, ω, damping law, how each ended), Table I (analytic, FFRF, ANCF
  and the errors), Figs. 7–10, the twist and the ω = 1 rad/s shapes, each beside one line on
  what the paper's figure shows, and the findings table (one column per field of
  :class:`~settether.reproduce.Finding`);
- ``docs/reproduction/*.png``: the figures, each at the highest resolution (up to
  :data:`DPI`) that keeps it under :data:`MAX_FIGURE_BYTES`.

The page is generated, never edited by hand: rerun the command to change it.
"""

from __future__ import annotations

import datetime
import subprocess
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from matplotlib.figure import Figure

from settether.progress import format_duration
from settether.reproduce import Finding, findings_markdown, table_markdown
from settether.results import RunResult, software_versions

__all__ = [
    "DPI",
    "FIGURES",
    "MAX_FIGURE_BYTES",
    "PAGE",
    "PAPER_SAYS",
    "git_commit",
    "provenance",
    "write_record",
]

#: the page, in the record folder
PAGE = "reproduction.md"
#: the figures' folder, in the record folder
FIGURES = "reproduction"
#: the largest size of one committed figure, bytes (the issue's bound, "about 300 KB")
MAX_FIGURE_BYTES = 300_000
#: the resolution tried first, dpi (a figure over the size bound is redrawn coarser)
DPI = 100

#: what each of the paper's figures shows (Valverde et al. 2003, §5), by figure name
PAPER_SAYS = {
    "fig7": "Fig. 7 (L = 30 m, n = 6, ω = 0.1 rad/s): the contactor's trajectory in space and "
    "its X–Z projection, a bounded path about the spin axis.",
    "fig8": "Fig. 8 (L = 30 m, 1500 s): X, Z, Y of the contactor for n = 1, 3, 6. At 0.02 rad/s "
    "all stay bounded, under ≈ 8 m in X and ≈ 10 m in Z, and the linear n = 1 has no Y motion; "
    "at 0.1 rad/s the linear n = 1 grows until Newton fails near 14 m, n = 6 stays slightly "
    "below n = 3.",
    "twist": "§5, no figure (L = 30 m, n = 6, ω = 0.1 rad/s): the rotation of the last "
    "section relative to the first peaks at 0.91° during the start-up, then vibrates by about "
    "0.6° about a stable twisted position.",
    "fig9": "Fig. 9 (L = 100 m, n = 15, ω = 0.4 rad/s): the contactor's X–Z path, a quarter "
    "circle that turns random until the integration stops near 450 s.",
    "fig10": "Fig. 10 (same run): the tether's X–Y shape at t = 375 s, the fourth mode shape, "
    "whose amplitude grows until the integration stops.",
    "omega1": "§5, no figure (L = 30 m, ω = 1 rad/s): the tether takes the shape of its third "
    "mode and becomes unstable.",
}


def provenance(directory: str | Path) -> dict[str, str]:
    """What produces a record into ``directory``, taken before its runs start: the commit
    (:func:`git_commit`, the record's own files excepted), the software versions and the UTC
    start time."""
    directory = Path(directory)
    return {
        "commit": git_commit(exclude=(directory / PAGE, directory / FIGURES)),
        "started": f"{datetime.datetime.now(datetime.UTC):%Y-%m-%d %H:%M} UTC",
        **software_versions(),
    }


def git_commit(exclude: Sequence[Path] = ()) -> str:
    """The checked-out commit of this package's repository, with "+ uncommitted changes" when
    a tracked file other than those in ``exclude`` differs from it; "unknown" outside git."""
    root = Path(__file__).resolve().parents[1]
    try:
        head = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "HEAD"], check=True, capture_output=True,
            text=True,
        ).stdout.strip()  # fmt: skip
        spec = [f":(exclude){p.resolve()}" for p in exclude]
        changed = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no", "--",
             str(root), *spec], check=True, capture_output=True, text=True,
        ).stdout.strip()  # fmt: skip
    except (OSError, subprocess.CalledProcessError):
        return "unknown (not a git checkout)"
    return f"{head} + uncommitted changes" if changed else head


def _save_figure(fig: Figure, path: Path) -> int:
    """Write ``fig`` as a PNG under :data:`MAX_FIGURE_BYTES` (coarser until it fits, down to
    a quarter of :data:`DPI`); returns the dpi used."""
    dpi = DPI
    while True:
        fig.savefig(path, dpi=dpi)
        size = path.stat().st_size
        if size <= MAX_FIGURE_BYTES or dpi <= DPI // 4:
            return dpi
        # the PNG's size scales about with its pixel count, dpi²
        dpi = max(DPI // 4, int(dpi * 0.95 * (MAX_FIGURE_BYTES / size) ** 0.5))


def _label(key: Any) -> str:
    return f"Fig. 8, ω {key[0]}critical, n = {key[1]}" if isinstance(key, tuple) else key


def _runs_table(runs: Mapping[Any, RunResult]) -> str:
    lines = [
        "| case | scenario | model | L (m) | n | ω (rad/s) | damping | status | t reached (s) "
        "| steps | wall (s) | energy balance error |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for key, r in runs.items():
        s = r.scenario
        damping = s.damping.law if s.damping.law == "none" else (
            f"{s.damping.law}, ξ = {s.damping.ratio:g}"
        )  # fmt: skip
        lines.append(
            f"| {_label(key)} | {s.name} | {r.model} | {s.tether.length:g} | "
            f"{s.ffrf.substructures} | {s.spin.omega_final:g} | {damping} | {r.status} | "
            f"{r.t_reached:.6g} | {r.steps} | {r.wall_seconds:.1f} | "
            f"{r.energy_balance_error:.2e} |"
        )
    return "\n".join(lines) + "\n"


def _command(record: Path, out: Path, workers: int, overrides: Sequence[str], long: bool) -> str:
    words = ["settether", "reproduce", "--record", str(record), "--out", str(out)]
    if workers != 1:
        words += ["--workers", str(workers)]
    if not long:
        words.append("--short")
    if overrides:
        words += ["--set", *overrides]
    return " ".join(words)


def write_record(
    directory: str | Path,
    *,
    figures: Mapping[str, Figure],
    findings: Sequence[Finding],
    table: Sequence[dict[str, Any]] | None,
    runs: Mapping[Any, RunResult],
    out: str | Path,
    workers: int,
    overrides: Sequence[str],
    long: bool,
    seconds: float,
    origin: Mapping[str, str] | None = None,
) -> Path:
    """Write the page and its figures into ``directory`` (module docstring); returns the page.

    ``figures``, ``findings``, ``table`` and ``runs`` are what
    :func:`settether.reproduce.reproduce` computed into ``out`` in ``seconds`` (s) with
    ``workers``, ``overrides`` and ``long``, named on the page so that it can be regenerated;
    ``origin``: the :func:`provenance` taken when that started (default: now).
    """
    directory = Path(directory)
    page, folder = directory / PAGE, directory / FIGURES
    origin = dict(origin if origin is not None else provenance(directory))
    commit, started = origin.pop("commit"), origin.pop("started")
    folder.mkdir(parents=True, exist_ok=True)
    run_seconds = sum(r.wall_seconds for r in runs.values())
    parts = [
        "# The paper's §5, reproduced\n",
        "Valverde, Escalona, Mayo & Domínguez, *Dynamic analysis of a light structure in outer "
        "space: short electrodynamic tether*, Multibody System Dynamics 10 (2003), §5: its "
        "Table I, Figs. 7–10 and its findings, recomputed by this code. Generated by "
        "`settether/record.py`; do not edit by hand, regenerate with\n",
        f"```sh\n{_command(directory, Path(out), workers, overrides, long)}\n```\n",
    ]
    if overrides:
        parts.append(
            f"**Every case ran with the overrides `{' '.join(overrides)}`: these are not the "
            "paper's cases.**\n"
        )
    parts += [
        "## Provenance\n",
        f"- commit: `{commit}`",
        f"- started {started}, took "
        f"{format_duration(seconds)} ({seconds:.0f} s wall, {workers} worker"
        f"{'s' if workers != 1 else ''}); the runs themselves took {run_seconds:.0f} s of wall "
        "time in all (a run already completed in the output folder is reused, with the time "
        "it took then)",
        "- software: " + ", ".join(f"{k} {v}" for k, v in origin.items()) + "\n",
        "## The runs\n",
        _runs_table(runs),
    ]
    if table is not None:
        parts += [
            "## Table I: natural frequencies of the clamped tether with the contactor\n",
            "Analytic (closed form, `settether.analytic`), the FFRF model at the paper's n and "
            "the ANCF reference; errors relative to the analytic value.\n",
            table_markdown(table),
        ]
    parts.append("## Figures\n")
    for name, fig in figures.items():
        png = folder / f"{name}.png"
        _save_figure(fig, png)
        said = PAPER_SAYS.get(name, name)
        parts += [f"**The paper:** {said}\n", f"![{name}]({FIGURES}/{png.name})\n"]
    held = sum(bool(f.holds) for f in findings)
    parts += [
        "## Findings\n",
        f"The paper's findings as hypotheses (MODEL.md §6), measured on the runs above: {held} "
        f"of {len(findings)} hold.\n",
        findings_markdown(findings),
    ]
    page.write_text("\n".join(parts))
    return page
