"""The dissertation's experiments as commands: one module each, run by name.

Each experiment module has ``SUMMARY`` (one line for ``hpsl experiment --list``) and
``run(*, quick, workers, engine, out, seed, echo) -> dict``, which writes a run folder
(:mod:`hpsl.experiments.report`) and returns the figures it printed. Closed-loop
trials run through :mod:`hpsl.experiments.trials`; the stacks come from
:mod:`hpsl.experiments.stacks`.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from types import ModuleType
from typing import Any, Callable

from hpsl.experiments.stacks import PRESETS, apartment_stack

__all__ = ["EXPERIMENTS", "PRESETS", "apartment_stack", "experiment", "run_experiment", "default_out"]

#: experiment name -> module (imported when the experiment is asked for)
EXPERIMENTS: dict[str, str] = {
    "apartment": "hpsl.experiments.apartment",
    "control-recognition": "hpsl.experiments.control_recognition",
    "discrete-peers": "hpsl.experiments.discrete_peers",
    "fuzzy-vs-discrete": "hpsl.experiments.fuzzy_vs_discrete",
    "hierarchy": "hpsl.experiments.hierarchy",
    "khepera-tasks": "hpsl.experiments.khepera_tasks",
    "recognition": "hpsl.experiments.recognition",
    "routine": "hpsl.experiments.routine",
    "sine": "hpsl.experiments.sine",
    "target-reaching": "hpsl.experiments.target_reaching",
}


def experiment(name: str) -> ModuleType:
    """The module of experiment ``name``; ``KeyError`` listing the valid names otherwise."""
    if name not in EXPERIMENTS:
        raise KeyError(f"unknown experiment {name!r}; choose one of: {', '.join(sorted(EXPERIMENTS))}")
    return importlib.import_module(EXPERIMENTS[name])


def default_out(name: str) -> Path:
    """Where a run folder goes by default: ``hpsl-out/experiments/NAME``."""
    return Path("hpsl-out") / "experiments" / name


def run_experiment(name: str, *, quick: bool = False, workers: int | None = None, engine: str = "process",
                   out: str | Path | None = None, seed: int = 0, strategy: str | None = None,
                   echo: Callable[[str], None] = print) -> dict[str, Any]:
    """Run experiment ``name`` (its ``--quick`` form with ``quick``) into the run folder ``out``.

    ``strategy`` (experiments whose ``run`` takes it): the observation layer's match-set
    rule, ``"contexts"`` or ``"paper7"``; ``None`` keeps the experiment's default.
    """
    import inspect

    from hpsl.psl.fuzzy import STRATEGIES
    from hpsl.experiments.trials import ENGINES, _check_workers

    module = experiment(name)
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {ENGINES}, got {engine!r}")
    if workers is not None:
        _check_workers(workers)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed must be a non-negative int, got {seed!r}")
    out = default_out(name) if out is None else Path(out)
    extra = {}
    if strategy is not None:
        if strategy not in STRATEGIES:
            raise ValueError(f"strategy must be one of {STRATEGIES}, got {strategy!r}")
        if "strategy" not in inspect.signature(module.run).parameters:
            raise ValueError(f"experiment {name!r} takes no strategy")
        extra["strategy"] = strategy
    return module.run(quick=quick, workers=workers, engine=engine, out=out, seed=seed, echo=echo, **extra)
