"""Routines in the apartment: where the order of behaviors matters, and a third layer knows it.

The teacher demonstrates Paper VII's four behaviors (ToTV, Wake, ToKitchen, Serve) ten
times each, and two routines (:func:`hpsl.teacher.apartment_routines`) four times each,
every step labelled with the behavior in charge:

- ``Breakfast``: Wake -> ToKitchen -> Serve -> ToTV (out of the bedroom, to the kitchen,
  the lap round the table, then to the TV);
- ``News``: Wake -> ToTV.

Both start at the bed (area 3) and share their first behavior: in the corridor only the
routine says whether the kitchen or the TV comes next. Two stacks learn the same
behaviors from the same demonstrations (the singles and the routines cut into one
demonstration per behavior, :func:`hpsl.layers.order.split_composites`):

- depth 2: observation layer and Bayesian context layer (the controller preset's
  switching prior), as in Paper VII's cases 8-10; it cannot be told a routine and from
  the corridor does what the evidence favours;
- depth 3: the same two layers under an :class:`hpsl.layers.OrderLayer` that learned the
  routines; trained once, then clamped to each routine in turn
  (:meth:`hpsl.stack.Stack.reconfigured`): "do routine B" with the same trained stack.

Every row drives from the same starts at the bed with the same seeds. A run performed
the routine when it reached the TV after the routine's places in order (Breakfast:
the kitchen, round the table through 8 and back into the kitchen, then the TV;
News: the TV without entering the kitchen first, see :class:`hpsl.experiments.trials.Goal`),
and succeeded when it also ended standing still at the TV.
"""

from __future__ import annotations

import time
import zlib
from pathlib import Path
from typing import Any, Callable

import numpy as np

from hpsl.experiments import report
from hpsl.experiments._common import phase, rerun_representative
from hpsl.experiments.report import RunFolder, markdown_table
from hpsl.experiments.trials import Goal, Trial, demonstrate, draw_starts, run_trials

SUMMARY = "Routines from the bed (Breakfast, News): depth 2 against depth 3 with an order layer clamped to each"
NAME = "routine"
Printer = Callable[[str], None]

BEHAVIORS = ("ToTV", "Wake", "ToKitchen", "Serve")
ROUTINES = ("Breakfast", "News")
GOALS = {
    "Breakfast": Goal("1", via=("2", "8", "2")),  # kitchen, the lap through 8 back to it, then the TV
    "News": Goal("1", avoid=("2",)),
}
DEPTHS = (2, 3)
#: A dominant behavior of the context layer counts in the order of behaviors when it lasts this long (ticks).
MIN_SEGMENT = 20



def _in_order(record: dict[str, Any]) -> bool:
    """Whether the run's dominant behaviors were exactly its routine's (the routine from its case name)."""
    return behaviors_in_order(record) == routine_steps(record["case"].split(", ")[1])


#: What ``--seeds`` pools per row (:mod:`hpsl.experiments.seeds`).
MEASURES = {
    "performed, stopped at TV": lambda r: bool(r["stopped_at_goal"]),
    "performed": lambda r: bool(r["goal_reached"]),
    "performed, no contact": lambda r: bool(r["goal_reached"]) and r["bumps"] == 0,
    "behaviors in order": _in_order,
}


def case_name(depth: int, routine: str) -> str:
    return f"depth {depth}, {routine}"


def routine_steps(routine: str) -> list[str]:
    """The routine's behaviors in order, from its teacher script's step labels."""
    from hpsl.teacher import apartment_routines

    steps: list[str] = []
    for step in apartment_routines()[routine].script:
        if not steps or steps[-1] != step.label:
            steps.append(step.label)
    return steps


def behaviors_in_order(record: dict[str, Any]) -> list[str]:
    """The context layer's dominant behaviors of a run, in order, each lasting at least MIN_SEGMENT ticks."""
    out: list[str] = []
    for name, _first, n in record["contexts"]["context"]:
        if n >= MIN_SEGMENT and name != "undecided" and (not out or out[-1] != name):
            out.append(name)
    return out


def stack(depth: int, seed: int, clamp: str | None = None) -> Any:
    """The untrained stack of a row: depth 2 (observation + Bayesian context layer) or 3 (and an order layer)."""
    from hpsl.experiments import apartment_stack
    from hpsl.layers import OrderLayer, OrderParams

    if depth not in DEPTHS:
        raise ValueError(f"depth must be one of {DEPTHS}, got {depth!r}")
    order = OrderLayer(OrderParams(clamp=clamp)) if depth == 3 else False
    return apartment_stack(seed=seed, recognition=order)


def _seed(seed: int, *key: int) -> int:
    return int(np.random.SeedSequence([seed, *key]).generate_state(1)[0])


def run(*, quick: bool = False, workers: int | None = None, engine: str = "process",
        out: str | Path = "hpsl-out/experiments/routine", seed: int = 0,
        echo: Printer = print) -> dict[str, Any]:
    """Run the rows; write the run folder ``out``; return the table's rows.

    ``quick``: the fake world, one demonstration of each behavior and routine, one run per
    row of 1,200 ticks (800 for News): a check that everything works, not a result.
    """
    from hpsl.demos import save_demonstrations
    from hpsl.experiments._common import train_and_save
    from hpsl.layers import OrderLayer, OrderParams, split_composites
    from hpsl.robots import KompaiLike
    from hpsl.teacher import apartment_behaviors, apartment_routines
    from hpsl.worlds.builtin import apartment

    t_start = time.perf_counter()
    folder = RunFolder(out, NAME, echo)
    sim = "fake" if quick else "dart"
    n_single, n_routine, runs = (1, 1, 1) if quick else (10, 4, 20)
    # measured (fake world, seed 0): Breakfast demonstrations last 2,629-2,663 ticks, News 603-683
    ticks = {"Breakfast": 1200, "News": 800} if quick else {"Breakfast": 4000, "News": 1600}
    description = apartment()
    world = description.to_json()
    robot = KompaiLike()
    cases = [(depth, routine) for depth in DEPTHS for routine in ROUTINES]
    echo(f"{NAME}{' (quick)' if quick else ''}: {len(cases)} rows x {runs} runs, "
         f"{'DART' if sim == 'dart' else 'fake world'}, seed {seed}")
    nominal = float(description.resolve_start("3")[2])
    starts = draw_starts(description, "3", runs, _seed(seed, 1, zlib.crc32(b"bed")), heading=nominal, jitter=0.2,
                         radius=robot.radius, height=robot.height)

    behaviors = apartment_behaviors()
    with phase(folder, "demonstrations", echo):
        demos = demonstrate({b: behaviors[b] for b in BEHAVIORS}, n_single, seed=seed, sim=sim, world=world,
                            workers=workers, engine=engine, progress=echo)
        demos += demonstrate(apartment_routines(), n_routine, seed=_seed(seed, 4), sim=sim, world=world,
                             workers=workers, engine=engine, progress=echo)
    save_demonstrations(folder.file("demonstrations.npz"), demos)
    files: dict[str, str] = {}
    stacks: dict[str, Any] = {}
    with phase(folder, "training", echo):
        # depth 2 learns what the layers under the order layer learn: the singles and the routines' pieces
        stacks["depth 2"] = train_and_save(stack(2, seed), split_composites(demos), folder.file("stacks/depth2.npz"))
        three = stack(3, seed).train(demos)
        for routine in ROUTINES:
            clamped = three.reconfigured("order", OrderLayer(OrderParams(clamp=routine)))
            path = folder.file(f"stacks/depth3-{routine.lower()}.npz")
            clamped.save(path)
            stacks[f"depth 3, {routine}"] = {"file": f"stacks/{path.name}", "demonstrations": len(demos),
                                             "clamp": routine}
            files[case_name(3, routine)] = str(path)
        for routine in ROUTINES:
            files[case_name(2, routine)] = str(folder.path / stacks["depth 2"]["file"])
        order_state = three.state("order")
        n_routines = sum(d.label in ROUTINES for d in demos)
        echo(f"  depth 2: {len(demos) - n_routines} single demonstrations and {n_routines} routines cut into "
             f"{stacks['depth 2']['demonstrations'] - len(demos) + n_routines} behaviors; depth 3: the same "
             "under an order layer that learned the routines whole, "
             + "; ".join(f"{r}: {' -> '.join(routine_steps(r))}" for r in order_state.contexts))

    trials = [Trial(files[case_name(depth, routine)], world, starts[j], seed=_seed(seed, 2, j), ticks=ticks[routine],
                    goal=GOALS[routine], sim=sim, case=case_name(depth, routine))
              for depth, routine in cases for j in range(runs)]
    with phase(folder, "trials", echo):
        records = run_trials(trials, workers=workers, engine=engine, progress=echo,
                             every=max(1, len(trials) // 20))

    rows = []
    for depth, routine in cases:
        rs = [r for r in records if r["case"] == case_name(depth, routine)]
        in_order = [_in_order(r) for r in rs]
        switches = [max(0, len(behaviors_in_order(r)) - 1) for r in rs]
        rows.append({"case": case_name(depth, routine), "depth": depth, "routine": routine, "runs": len(rs),
                     "performed": sum(MEASURES["performed"](r) for r in rs),
                     "stopped": sum(MEASURES["performed, stopped at TV"](r) for r in rs),
                     "clean": sum(MEASURES["performed, no contact"](r) for r in rs),
                     "in_order": int(sum(in_order)),
                     "switches_per_minute": float(np.mean(switches)) * 60.0 * 20.0 / ticks[routine],
                     "bumps": float(np.mean([r["bumps"] for r in rs]))})
    folder.write_config({"quick": quick, "seed": seed, "sim": sim, "single_demonstrations": n_single,
                         "routine_demonstrations": n_routine, "runs_per_row": runs, "ticks": ticks,
                         "goals": {k: g.to_json() for k, g in GOALS.items()},
                         "routines": {r: routine_steps(r) for r in ROUTINES}, "starts": starts,
                         "trial_seeds": [t.seed for t in trials[:runs]], "stacks": stacks,
                         "min_segment": MIN_SEGMENT, "preset": "controller", "timing": "change"})
    folder.write_trials(records)
    table = markdown_table(
        ["row", "runs", "performed, stopped at TV", "performed", "no contact", "behaviors in order",
         "behavior switches/min", "bumps/run"],
        [[r["case"], r["runs"], f"{r['stopped']} ({r['stopped'] / r['runs']:.0%})", r["performed"], r["clean"],
          r["in_order"], f"{r['switches_per_minute']:.2f}", f"{r['bumps']:.1f}"] for r in rows])
    folder.write_table("Routines from the bed: depth 2 and depth 3" + (" (quick check, not a result)" if quick else ""),
                       table, [f"{runs} runs per row from the bed (area 3), {'DART' if sim == 'dart' else 'fake world'}, "
                               f"{n_single} demonstrations per behavior and {n_routine} per routine, seed {seed}; "
                               "ticks per run " + ", ".join(f"{k} {v}" for k, v in ticks.items()) + " (20 Hz).",
                               "performed: Breakfast entered the kitchen (2), then 8, then the kitchen again, then "
                               "the TV (1); News entered the TV without entering the kitchen first. Stopped: and "
                               "in the TV area at the end, < 0.1 m moved over the last 40 ticks.",
                               f"behaviors in order: the context layer's dominant behaviors (those lasting >= "
                               f"{MIN_SEGMENT} ticks) were exactly the routine's, in its order.",
                               "behavior switches/min: how often the context layer's dominant behavior changed, "
                               "which is how often the order layer sees an event (the robot's events come 1,200 "
                               "a minute).",
                               "depth 2 is one stack for both routines (it cannot be told which); depth 3 is one "
                               "trained stack clamped to each routine in turn."])
    with phase(folder, "figures and recordings", echo):
        if report.plots_available(echo):
            for depth, routine in cases:
                rs = [r for r in records if r["case"] == case_name(depth, routine)]
                report.plot_paths(folder.file(f"paths-depth{depth}-{routine.lower()}.png"), description, rs,
                                  f"{case_name(depth, routine)}: {sum(r['stopped_at_goal'] for r in rs)}/{len(rs)} "
                                  "performed and stopped at the TV",
                                  colour_of=lambda r: "tab:green" if r["stopped_at_goal"] else "tab:red",
                                  legend={"performed, stopped at TV": "tab:green", "did not": "tab:red"})
            echo(f"  figures {folder.path}/paths-*.png")
        for depth, routine in cases:
            k = next(i for i, t in enumerate(trials) if t.case == case_name(depth, routine))
            rerun_representative(folder, trials[k], records[k], f"depth{depth}-{routine.lower()}-run-0", echo)
    wall = time.perf_counter() - t_start
    folder.finish(workers=workers, engine=engine, wall_s=round(wall, 3), trials=len(trials))
    echo(f"run folder {folder.path} ({wall:.1f} s)")
    return {"rows": rows, "records": records, "folder": str(folder.path)}
