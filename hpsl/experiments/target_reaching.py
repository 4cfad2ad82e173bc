"""Paper VI: ToTV from 10 unseen starts x 10 runs, PSL against kNN cloning, GMR and the fallback alone.

The teacher demonstrates ToTV ten times (from areas 2, 4, 5 and 6). Six stacks learn
them, all from :func:`hpsl.experiments.apartment_stack`:

- ``PSL``: the stack as it is (PSL inverse, view seeker, reactive fallback, trust arbiter);
- ``PSL, no seeker``: the same stack with the arbiter choosing between the PSL inverse
  and the fallback only (:class:`hpsl.modules.ViewSeeker` left out), to show what
  turning towards a familiar view adds;
- ``PSL, condensed``: the same stack with a condensed library
  (``ObservationParams(condense=0.8)``, :meth:`hpsl.psl.FuzzyPSL.condensed`: the
  hypotheses the others do not already predict; about a third of the library), to show
  what the smaller library keeps and loses;
- ``kNN cloning``: :class:`hpsl.modules.NearestNeighbourInverse` in place of the PSL
  inverse (``stack.replace("inverse", ...)``), the same fallback behind it;
- ``GMR``: :class:`hpsl.modules.GMRInverse` (Gaussian mixture regression, ``gmr``
  package) in the same place, behind the same fallback; it needs the optional extra
  ``hpsl[peers]`` and is left out, with one line saying so, without it;
- ``fallback alone``: the arbiter listens to the reactive fallback only (a wanderer
  that avoids obstacles: the floor any learner must beat).

The starts are drawn uniformly in the free space of the living room and the corridor
east of the junction, outside the demonstrated start areas (2, 4, 5, 6), the TV (1)
and the passage in front of it (8), with a uniform heading, before any run and never
again after; every method drives from the same starts with the same seeds. A run
reaches the TV when it enters the TV area from outside it (a start is never inside
it); the headline, as in Paper VI, counts only runs that reached it without contact
(no contact in the whole run).
"""

from __future__ import annotations

import time
import zlib
from pathlib import Path
from typing import Any, Callable

import numpy as np

from hpsl.experiments import report
from hpsl.experiments._common import phase, rerun_representative, train_and_save
from hpsl.experiments.report import RunFolder, markdown_table
from hpsl.experiments.trials import Goal, Trial, demonstrate, draw_starts, run_trials

SUMMARY = "Paper VI: ToTV from 10 unseen starts x 10 runs; PSL (with and without the view seeker) vs kNN cloning vs GMR vs the fallback alone"
NAME = "target-reaching"
Printer = Callable[[str], None]

METHODS = ("PSL", "PSL, no seeker", "PSL, condensed", "kNN cloning", "GMR", "fallback alone")
FILE_NAMES = {"PSL": "psl", "PSL, no seeker": "psl-no-seeker", "PSL, condensed": "psl-condensed",
              "kNN cloning": "knn", "GMR": "gmr", "fallback alone": "fallback"}
EXCLUDE = ("1", "2", "4", "5", "6", "8")
PAPER = {"PSL": "79%"}

#: What ``--seeds`` pools per method (:mod:`hpsl.experiments.seeds`): reached without
#: contact is Paper VI's success.
MEASURES = {
    "reached TV, no contact": lambda r: bool(r["goal_reached"]) and r["bumps"] == 0,
    "reached TV": lambda r: bool(r["goal_reached"]),
    "stopped at TV": lambda r: bool(r["stopped_at_goal"]),
}


def start_areas() -> list[Any]:
    """The living room and the corridor east of the junction, as regions to draw starts in."""
    from hpsl.worlds.description import Region

    return [Region("living room", (6.05, 0.05), (11.95, 7.95)),
            Region("corridor", (3.8, 2.85), (6.05, 4.35))]


def _stack(method: str, seed: int) -> Any:
    from hpsl.experiments import apartment_stack
    from hpsl.modules import GMRInverse, GMRParams, NearestNeighbourInverse, TrustArbiter

    if method == "PSL, condensed":
        return apartment_stack(seed=seed, condense=0.8)
    stack = apartment_stack(seed=seed)
    if method == "kNN cloning":
        return stack.replace("inverse", NearestNeighbourInverse())
    if method == "GMR":
        return stack.replace("inverse", GMRInverse(GMRParams(seed=seed)))
    if method == "fallback alone":
        return stack.replace("arbiter", TrustArbiter(candidates=("fallback/command",)))
    if method == "PSL, no seeker":
        return stack.replace("arbiter", TrustArbiter(candidates=("inverse/command", "fallback/command")))
    return stack


def available_methods(echo: Printer) -> tuple[str, ...]:
    """:data:`METHODS` less those whose package is missing (one line says which extra adds them)."""
    try:
        import gmr  # noqa: F401
    except ImportError:
        echo("GMR left out: the gmr package is not installed (pip install 'hpsl[peers]' adds it)")
        return tuple(m for m in METHODS if m != "GMR")
    return METHODS


def _file_name(method: str) -> str:
    return FILE_NAMES[method]


def _seed(seed: int, *key: int) -> int:
    return int(np.random.SeedSequence([seed, *key]).generate_state(1)[0])


def run(*, quick: bool = False, workers: int | None = None, engine: str = "process",
        out: str | Path = "hpsl-out/experiments/target-reaching", seed: int = 0,
        echo: Printer = print) -> dict[str, Any]:
    """Run the three methods; write the run folder ``out``; return the table's rows.

    ``quick``: the fake world, two ToTV demonstrations, 3 starts x 1 run of 300 ticks.
    """
    from hpsl.robots import KompaiLike
    from hpsl.teacher import apartment_behaviors
    from hpsl.worlds.builtin import apartment

    t_start = time.perf_counter()
    folder = RunFolder(out, NAME, echo)
    sim = "fake" if quick else "dart"
    n_demos, n_starts, runs, ticks = (2, 3, 1, 300) if quick else (10, 10, 10, 900)
    description = apartment()
    world = description.to_json()
    robot = KompaiLike()
    goal = Goal("1")
    methods = available_methods(echo)
    echo(f"{NAME}{' (quick)' if quick else ''}: {len(methods)} methods x {n_starts} starts x {runs} runs, "
         f"{'DART' if sim == 'dart' else 'fake world'}, seed {seed}")
    starts = draw_starts(description, start_areas(), n_starts, _seed(seed, 1, zlib.crc32(b"unseen")),
                         radius=robot.radius, height=robot.height, exclude=EXCLUDE)
    with phase(folder, "demonstrations", echo):
        demos = demonstrate({"ToTV": apartment_behaviors()["ToTV"]}, n_demos, seed=seed, sim=sim,
                            world=world, workers=workers, engine=engine, progress=echo)
    stacks: dict[str, dict[str, Any]] = {}
    with phase(folder, "training", echo):
        for method in methods:
            name = _file_name(method)
            stacks[method] = train_and_save(_stack(method, seed), demos, folder.file(f"stacks/{name}.npz"))
            echo(f"  {method}: library {stacks[method]['library_size']}")
    trials = [Trial(str(folder.path / stacks[method]["file"]), world, starts[s], seed=_seed(seed, 2, s, j),
                    ticks=ticks, goal=goal, sim=sim, case=method)
              for method in methods for s in range(n_starts) for j in range(runs)]
    with phase(folder, "trials", echo):
        records = run_trials(trials, workers=workers, engine=engine, progress=echo,
                             every=max(1, len(trials) // 20))
    rows = []
    for method in methods:
        rs = [r for r in records if r["case"] == method]
        ticks_to = [r["goal_tick"] for r in rs if r["goal_reached"]]
        rows.append({"method": method, "runs": len(rs), "reached": sum(r["goal_reached"] for r in rs),
                     "clean": sum(MEASURES["reached TV, no contact"](r) for r in rs),
                     "stopped": sum(r["stopped_at_goal"] for r in rs),
                     "library": stacks[method]["library_size"],
                     "bumps": float(np.mean([r["bumps"] for r in rs])),
                     "coverage": float(np.mean([r["coverage"] for r in rs])),
                     "ticks_median": float(np.median(ticks_to)) if ticks_to else None})
    folder.write_config({"quick": quick, "seed": seed, "sim": sim, "demonstrations": n_demos,
                         "starts": starts, "runs_per_start": runs, "ticks": ticks, "goal": goal.to_json(),
                         "methods": list(methods), "exclude": list(EXCLUDE),
                         "start_areas": [a.to_json() for a in start_areas()], "stacks": stacks,
                         "trial_seeds": [t.seed for t in trials if t.case == methods[0]],
                         "preset": "controller", "timing": "change"})
    folder.write_trials(records)
    table = markdown_table(
        ["method", "runs", "reached TV, no contact", "reached TV", "stopped at TV", "bumps/run", "coverage",
         "ticks to TV (median)", "library", "paper"],
        [[r["method"], r["runs"], f"{r['clean']} ({r['clean'] / r['runs']:.0%})", r["reached"], r["stopped"],
          f"{r['bumps']:.1f}", f"{r['coverage']:.0%}",
          "-" if r["ticks_median"] is None else f"{r['ticks_median']:.0f}", r["library"],
          PAPER.get(r["method"], "-")]
         for r in rows])
    folder.write_table("Paper VI: ToTV from unseen starts" + (" (quick check, not a result)" if quick else ""),
                       table, [f"{n_starts} starts x {runs} runs per method, {ticks} ticks (20 Hz), "
                               f"{n_demos} ToTV demonstrations, {'DART' if sim == 'dart' else 'fake world'}, "
                               f"seed {seed}",
                               "starts: uniform in the free living room and corridor, outside areas "
                               + ", ".join(EXCLUDE) + ", uniform heading, drawn once before any run",
                               "reached TV: entered the TV area from outside it; no contact: and no tick in "
                               "contact with a wall or furniture in the whole run (Paper VI's success)",
                               "coverage: share of ticks the observation layer had a prediction with trust > 0 "
                               "(whichever module then drove)",
                               "library: hypotheses of the observation layer's library (the same for every "
                               "method but the condensed one)"])
    with phase(folder, "figures and recordings", echo):
        if report.plots_available(echo):
            for method in methods:
                rs = [r for r in records if r["case"] == method]
                name = _file_name(method)
                report.plot_paths(folder.file(f"paths-{name}.png"), description, rs,
                                  f"{method}: {sum(r['goal_reached'] for r in rs)}/{len(rs)} reached the TV",
                                  colour_of=lambda r: "tab:green" if r["goal_reached"] else "tab:red",
                                  legend={"reached the TV": "tab:green", "did not": "tab:red"})
            echo(f"  figures {folder.path}/paths-*.png")
        for method in methods:
            k = next(i for i, t in enumerate(trials) if t.case == method)
            rerun_representative(folder, trials[k], records[k], f"{_file_name(method)}-run-0", echo)
    wall = time.perf_counter() - t_start
    folder.finish(workers=workers, engine=engine, wall_s=round(wall, 3), trials=len(trials))
    echo(f"run folder {folder.path} ({wall:.1f} s)")
    return {"rows": rows, "records": records, "folder": str(folder.path)}
