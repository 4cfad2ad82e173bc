"""Paper V table I: recognizing load-transport-unload's skills with PSLE and PSLH.

:func:`corridor_recognition_job` is ``hpsl recognize``; ``hpsl experiment recognition``
runs it into a run folder (``--quick``: two demonstrations per skill, one test run).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

__all__ = ["corridor_recognition_job", "run", "SUMMARY"]

SUMMARY = "Paper V table I: PSLE and PSLH recognition of load-transport-unload (Khepera corridor)"
Printer = Callable[[str], None]


def corridor_recognition_job(*, demos_per_skill: int = 10, tests: int = 10, nu: int = 10,
                             seed: int = 0, echo: Printer = print) -> dict[str, Any]:
    """Recognize the skills of load-transport-unload with PSLE and PSLH (Paper V, Table I),
    and with the switching recognizer (:func:`hpsl.psl.switching_recognition`).

    The scripted teacher demonstrates Load, Corridor and Unload separately
    (``demos_per_skill`` each) with the Khepera-like robot in the fake corridor world;
    the discrete run of each demonstration (``KheperaLike.symbols``) trains one
    DiscretePSL per skill (PSLE) and one for all (PSLH). Then ``tests`` demonstrations
    of the whole task are recognized symbol by symbol over a window of ``nu`` and
    compared with the teacher's per-step labels (the template). Returns the mean
    recognition error of each method and the per-test figures.
    """
    from hpsl.psl import (ArbitratedPSL, DiscretePSL, psle_responsibilities, pslh_responsibilities,
                          recognition_error, switching_recognition, template)
    from hpsl.robots import KheperaLike
    from hpsl.teacher import Teacher, corridor_tasks
    from hpsl.worlds import FakeWorld, corridor

    if demos_per_skill < 1 or tests < 1:
        raise ValueError("demos_per_skill and tests must be >= 1")
    robot = KheperaLike()
    teacher = Teacher(FakeWorld(corridor(), robot, seed=seed), seed=seed)
    tasks = corridor_tasks()
    skills = ("Load", "Corridor", "Unload")
    t0 = time.perf_counter()
    runs = {s: [robot.symbols(d.events) for d in teacher.demonstrations(tasks[s], n=demos_per_skill)]
            for s in skills}
    whole = teacher.demonstrations(tasks["LoadTransportUnload"], n=tests)
    echo(f"Paper V recognition: {demos_per_skill} demonstrations of each of {', '.join(skills)}, "
         f"{tests} of the whole task (Khepera-like robot, fake corridor world, "
         f"{time.perf_counter() - t0:.1f} s)")
    alone, together = {}, DiscretePSL()
    for s in skills:
        alone[s] = DiscretePSL()
        alone[s].learn_many(runs[s])
        together.learn_many(runs[s])
    names = {s.lower(): s for s in skills}
    # the switching recognizer (docs/recognition.md): per-skill likelihoods from short-bodied
    # ArbitratedPSL models, filtered with a switching prior
    short = {}
    for s in skills:
        short[s] = ArbitratedPSL(eager=2, max_length=2)
        short[s].learn_many(runs[s])
    errors: dict[str, list[float]] = {"PSLE": [], "PSLH": [], "switching": []}
    for d in whole:
        seq = robot.symbols(d.events)
        # the run is y_0, u_1, y_1, ...: u_t and y_t both belong to step t
        labels = [d.step_labels[0]] + [lab for lab in d.step_labels[1:] for _ in (0, 1)]
        truth = template([names[lab] for lab in labels], skills)
        errors["PSLE"].append(recognition_error(psle_responsibilities(alone, seq, nu=nu), truth))
        errors["PSLH"].append(recognition_error(pslh_responsibilities(together, runs, seq, nu=nu), truth))
        errors["switching"].append(recognition_error(switching_recognition(short, seq), truth))
    b = len(skills)
    echo(f"  recognition error over {tests} runs (window nu = {nu}; uniform guess "
         f"{2 * (b - 1) / b**2:.3f}; Paper V: PSLH 0.147, PSLE 0.217):")
    for method, errs in errors.items():
        echo(f"    {method}: {np.mean(errs):.3f} (runs {min(errs):.3f}-{max(errs):.3f})")
    return {"errors": {m: float(np.mean(e)) for m, e in errors.items()}, "per_run": errors}


def run(*, quick: bool = False, workers: int | None = None, engine: str = "process",
        out: str | Path = "hpsl-out/experiments/recognition", seed: int = 0,
        echo: Printer = print) -> dict[str, Any]:
    """The recognition job into the run folder ``out`` (serial: ``workers`` and ``engine``
    are noted, not used).
    Writes ``config.json``, ``table.md`` and ``run.json`` into the run folder ``out``.
    """
    from hpsl.experiments.report import RunFolder, markdown_table

    t0 = time.perf_counter()
    folder = RunFolder(out, "recognition", echo)
    params = dict(demos_per_skill=2, tests=1, nu=10) if quick else dict(demos_per_skill=10, tests=10, nu=10)
    result = corridor_recognition_job(seed=seed, echo=echo, **params)
    folder.write_config({"quick": quick, "seed": seed, **params})
    paper = {"PSLE": "0.217", "PSLH": "0.147", "switching": "-"}
    rows = [[m, f"{e:.3f}", f"{min(result['per_run'][m]):.3f}-{max(result['per_run'][m]):.3f}", paper[m]]
            for m, e in result["errors"].items()]
    folder.write_table("Paper V table I: recognition error" + (" (quick check, not a result)" if quick else ""),
                       markdown_table(["method", "error", "runs", "paper"], rows),
                       [f"{params['tests']} test runs, {params['demos_per_skill']} demonstrations per skill, "
                        f"window nu = {params['nu']}; a uniform guess over three skills scores 0.444"])
    folder.finish(workers=workers, engine=engine, wall_s=round(time.perf_counter() - t0, 3),
                  note="runs serially in this process")
    return {**result, "folder": str(folder.path)}
