"""Pieces the apartment experiments share: timed phases, trained stacks, representative re-runs."""

from __future__ import annotations

import importlib
import json
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Callable, Iterator, Sequence

import attrs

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


@attrs.frozen
class StackJob:
    """One stack to train in a worker: ``module:function(**kwargs)`` builds it untrained; it
    learns the demonstrations of ``demonstrations`` (a file) labelled one of ``labels``
    (relabelled ``relabel`` when given) and is saved to ``path``."""

    builder: str
    kwargs: dict
    demonstrations: str
    labels: tuple
    path: str
    relabel: str | None = None


_DEMOS: dict[str, Any] = {}


def _train_task(job: StackJob) -> dict[str, Any]:
    from hpsl.demos import load_demonstrations

    key = str(Path(job.demonstrations).resolve())
    if key not in _DEMOS:
        _DEMOS.clear()  # one experiment's demonstrations at a time
        _DEMOS[key] = load_demonstrations(key)
    chosen = [d for d in _DEMOS[key] if d.label in job.labels]
    if job.relabel is not None:
        chosen = relabel(chosen, job.relabel)
    module, function = job.builder.split(":")
    stack = getattr(importlib.import_module(module), function)(**job.kwargs)
    t0 = time.perf_counter()
    info = train_and_save(stack, chosen, Path(job.path))
    return {**info, "seconds": time.perf_counter() - t0}


def train_stacks(jobs: Sequence[StackJob], *, workers: int | None, engine: str,
                 echo: Printer) -> list[dict[str, Any]]:
    """Train and save the stacks of ``jobs`` over the workers; what each learned, in order."""
    from hpsl.experiments.trials import map_tasks

    # the big ones first, so that no worker starts a long training last
    order = sorted(range(len(jobs)), key=lambda i: -len(jobs[i].labels))
    done = map_tasks(_train_task, [jobs[i] for i in order], what="stacks", workers=workers, engine=engine,
                     progress=None)
    infos: list[dict[str, Any]] = [{} for _ in jobs]
    for i, info in zip(order, done):
        infos[i] = info
    for job, info in zip(jobs, infos):
        echo(f"  {Path(job.path).stem}: {info['demonstrations']} demonstrations, contexts "
             f"{', '.join(info['labels'])}, library {info['library_size']} ({info['seconds']:.1f} s)")
    return [{k: v for k, v in info.items() if k != "seconds"} for info in infos]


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
