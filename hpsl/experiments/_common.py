"""Pieces the apartment experiments share: timed phases, trained stacks, representative re-runs."""

from __future__ import annotations

import json
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Callable, Iterator, Sequence

from hpsl.experiments.report import RunFolder, plot_responsibility
from hpsl.experiments.trials import Trial, run_trial

Printer = Callable[[str], None]


@contextmanager
def phase(folder: RunFolder, name: str, echo: Printer) -> Iterator[None]:
    """Time a phase: one line when it starts and one when it ends; the time goes to run.json."""
    echo(f"{name} ...")
    t0 = time.perf_counter()
    yield
    dt = time.perf_counter() - t0
    folder.phase(name, dt)
    echo(f"  {name}: {dt:.1f} s")


def relabel(demos: Sequence[Any], label: str) -> list[Any]:
    """The demonstrations as one behavior called ``label`` (one PSL context for all)."""
    import attrs

    return [attrs.evolve(d, label=label, step_labels=None) for d in demos]


def train_and_save(stack: Any, demos: Sequence[Any], path: Path) -> dict[str, Any]:
    """Train ``stack`` on ``demos``, save it to ``path``; what was learned, for config.json."""
    stack.train(demos)
    stack.save(path)
    library = len(stack.state("observation").backend)
    return {"file": f"stacks/{path.name}", "demonstrations": len(demos),
            "labels": sorted({d.label for d in demos}), "library_size": library}


def rerun_representative(folder: RunFolder, trial: Trial, record: dict[str, Any], name: str,
                         echo: Printer, lam_figure: bool = False, plots: bool = False) -> None:
    """Run ``trial`` again here with a rerun sink (``NAME.rrd``), check it reproduces its
    record exactly, and plot its responsibilities (``NAME-responsibility.png``)."""
    sinks = []
    try:
        from hpsl.viz import RerunSink

        sinks = [RerunSink(folder.file(f"{name}.rrd"))]
    except ImportError as exc:  # rerun-sdk missing: the record is still checked
        echo(f"  recording skipped: {exc}")
    results: list[Any] = []
    again = run_trial(trial, sinks=sinks, result=results)
    if json.dumps(again) != json.dumps(record):
        raise RuntimeError(f"trial {name} did not reproduce its record when run again: the run is "
                           "not deterministic")
    if sinks:
        echo(f"  recorded {folder.path / (name + '.rrd')} (open with: rerun {folder.path / (name + '.rrd')})")
    if lam_figure and plots:
        res = results[0]
        for layer, lam in res.responsibility.items():
            if lam.shape[1] > 1:
                p = plot_responsibility(folder.file(f"{name}-responsibility.png"), lam, res.contexts[layer],
                                        0.05, f"{name}: responsibilities ({layer} layer)")
                echo(f"  figure {p}")
                break
