"""Paper VII table 1: control with and without context recognition, 10 cases x 20 runs.

The scripted teacher demonstrates ToTV, Wake, ToKitchen and Serve ten times each in
the apartment. Each case trains one stack (:func:`hpsl.experiments.apartment_stack`)
on a subset of the demonstrations and lets it drive the robot from a start area:

- cases 1-4: one behavior set, one context (case 2: ToTV and Wake merged into one);
- cases 5-7: all four behaviors relabelled as ONE context ("all");
- cases 8-10: all four as separate contexts, recognized online by the Bayesian
  context layer;
- cases C1, C2 (beyond the paper): all four as contexts, with the context layer clamped
  to ToTV / ToKitchen (:class:`hpsl.layers.ClampedContextLayer`): the behavior is
  commanded from above, from the junction (area 6).

Beside the table, the section 6.2 figure: the teacher drives a manual tour that visits
the behaviors (:func:`tour_behavior`), the stack trained on all four as separate
contexts recognizes it replayed (no control), and ``tour-responsibility.png`` shows the
responsibilities over time with the teacher's behavior shaded.

Each run ends in one of the paper's outcomes: the first of the TV (area 1) and the
kitchen (area 2) the robot arrives at, or "fail" when it reaches neither. "reached
goal" is stricter: the case's goal reached the demonstrated way (kitchen without
passing 8, i.e. not around the table; Serve's lap through 8 back to 2); "stopped"
adds standing still in the goal at the end (see :func:`hpsl.experiments.trials.run_trial`).
"""

from __future__ import annotations

import time
import zlib
from collections import Counter
from pathlib import Path
from typing import Any, Callable

import attrs
import numpy as np

from hpsl.experiments import report
from hpsl.demos import save_demonstrations
from hpsl.experiments._common import StackJob, phase, rerun_representative, train_stacks
from hpsl.experiments.report import RunFolder, markdown_table
from hpsl.experiments.trials import Goal, Trial, demonstrate, draw_starts, run_trials

SUMMARY = "Paper VII table 1: 10 cases x 20 runs, one context vs separate contexts with recognition"
NAME = "control-recognition"
Printer = Callable[[str], None]

BEHAVIORS = ("ToTV", "Wake", "ToKitchen", "Serve")
OUTCOME_REGIONS = {"1": "TV", "2": "kitchen"}
GOALS = {
    "TV": Goal("1"),
    "kitchen": Goal("2", avoid=("8",)),  # the demonstrated way, not around the table
    "lap": Goal("2", via=("8",)),  # Serve: out of the kitchen, through 8, back
}


@attrs.frozen
class Case:
    """One test case: what the stack learns, how its contexts are set, where the robot starts."""

    name: str
    training: tuple[str, ...]
    contexts: str  # "one": the training set as one context; "separate": one per behavior; "clamped"
    start: str
    goal: str
    paper: str = ""
    clamp: str | None = None

    @property
    def stack_name(self) -> str:
        if self.contexts == "clamped":
            return f"clamped-{self.clamp.lower()}"
        joined = "+".join(self.training) if len(self.training) < 4 else "all"
        return f"{joined.lower()}-{self.contexts}"

    @property
    def label(self) -> str:
        if self.contexts == "clamped":
            return f"clamped to {self.clamp}"
        if len(self.training) < 4:
            return " + ".join(self.training)
        return "all, one context" if self.contexts == "one" else "all, separate contexts"


PAPER_CASES = (
    Case("1", ("ToTV",), "one", "3", "TV", "12/0/8"),
    Case("2", ("ToTV", "Wake"), "one", "3", "TV", "18/0/2"),
    Case("3", ("ToKitchen",), "one", "7", "kitchen", "0/19/1"),
    Case("4", ("Serve",), "one", "2", "lap", "0/19/1"),
    Case("5", BEHAVIORS, "one", "3", "TV", "1/13/6"),
    Case("6", BEHAVIORS, "one", "7", "kitchen", "5/2(12)/3"),
    Case("7", BEHAVIORS, "one", "2", "lap", "5/14/1"),
    Case("8", BEHAVIORS, "separate", "3", "TV", "15/3/2"),
    Case("9", BEHAVIORS, "separate", "7", "kitchen", "3/13(15)/2"),
    Case("10", BEHAVIORS, "separate", "10", "kitchen", "0/17/3"),
)
CLAMPED_CASES = (
    Case("C1", BEHAVIORS, "clamped", "6", "TV", "", clamp="ToTV"),
    Case("C2", BEHAVIORS, "clamped", "6", "kitchen", "", clamp="ToKitchen"),
)
#: What ``--seeds`` pools per case (:mod:`hpsl.experiments.seeds`).
MEASURES = {
    "reached goal": lambda r: bool(r["goal_reached"]),
    "reached goal, no contact": lambda r: bool(r["goal_reached"]) and r["bumps"] == 0,
    "stopped at goal": lambda r: bool(r["stopped_at_goal"]),
}
#: The manual tour's figures, one per seed.
SCALARS = {
    "manual tour: right context share": lambda res: res["tour"]["right_share"],
    "manual tour: recognition error": lambda res: res["tour"]["recognition_error"],
}

#: Cases whose first run is recorded to .rrd (8 is the paper's figure 2).
REPRESENTATIVE = ("4", "8", "9", "10", "C1")


#: No demonstrated behavior drives into the bedroom: the tour's leg from 6 to the bed.
TOUR_NONE = "none"


def tour_behavior() -> Any:
    """Paper VII section 6.2's manual tour as a teacher script, each leg labelled with the
    behavior whose demonstrations drive it (the shaded truth of the figure).

    7 -> 6 (ToKitchen's start), into the bedroom to the bed 3 (no behavior: ``"none"``),
    back out through 6 to the corridor 5 (Wake), round the table's west side to 8 (ToTV's
    way past the table), on round its east side into the kitchen 2 (the second half of
    Serve's lap), turn, a second lap up the west side to 8 (Serve's first half), and left
    to the TV 1 (ToTV). The legs are timed by the areas reached, not by the paper's
    seconds (the apartment is larger than the paper's, docs/worlds.md).
    """
    import math

    from hpsl.teacher import Behavior, GoTo, Turn, Wait

    return Behavior("tour", [
        GoTo("6", "ToKitchen", tolerance=0.3),
        GoTo("3", TOUR_NONE, tolerance=0.3),
        GoTo("6", "Wake", tolerance=0.3),
        GoTo("5", "Wake", tolerance=0.3),
        GoTo((7.6, 5.6), "ToTV", pace=0.3, tolerance=0.3),
        GoTo("8", "ToTV", pace=0.3, tolerance=0.3),
        GoTo((10.4, 5.6), "Serve", pace=0.25, tolerance=0.3),
        GoTo((10.4, 2.3), "Serve", pace=0.25, tolerance=0.3),
        GoTo("2", "Serve", pace=0.3),
        Turn("Serve", heading=-math.pi / 2),
        GoTo((7.6, 2.3), "Serve", pace=0.3, tolerance=0.3),
        GoTo((7.6, 5.6), "Serve", pace=0.25, tolerance=0.3),
        GoTo("8", "Serve", pace=0.25, tolerance=0.3),
        GoTo("1", "ToTV"),
        Wait(1.0, "ToTV"),
    ], starts=("7",))


def manual_tour(folder: RunFolder, stack_file: str | Path, *, sim: str, seed: int, echo: Printer,
                plots: bool) -> dict[str, Any]:
    """Drive the tour with the teacher, recognize it with the stack in ``stack_file``
    (replayed, no control) and plot the responsibilities with the truth shaded
    (``tour-responsibility.png``); the recognition figures of the tour."""
    from hpsl.psl import recognition_error, template
    from hpsl.stack import Replay, Stack
    from hpsl.teacher import Teacher
    from hpsl.experiments.trials import make_world
    from hpsl.worlds.builtin import apartment

    description = apartment()
    teacher = Teacher(make_world(sim, description, seed), seed=seed)
    demo = teacher.demonstrate(tour_behavior(), start="7", seed=_seed(seed, 3))
    stack = Stack.load(stack_file)
    res = stack.run(Replay(demo.events, layout=demo.layout, dt=1.0 / demo.rate), len(demo.events), seed=seed)
    layer = "recognition" if "recognition" in res.responsibility else "context"  # what reports, not what steers
    contexts = list(res.contexts[layer])
    lam = np.asarray(res.responsibility[layer], dtype=float)
    truth = list(demo.step_labels)
    # judged: the ticks of a behavior the stack knows (all but the bedroom leg for the four contexts)
    judged = np.array([t in contexts for t in truth])
    if not judged.any():
        raise ValueError(f"the stack's contexts {contexts} include none of the tour's behaviors")
    dominant = np.array(res.dominant(layer))
    right = float(np.mean(dominant[judged] == np.array(truth)[judged]))
    err = recognition_error(lam[judged], template([t for t in truth if t in contexts], contexts))
    legs = []
    for t, label in enumerate(truth):
        if not legs or legs[-1][0] != label:
            legs.append([label, t, 1])
        else:
            legs[-1][2] += 1
    dt = 1.0 / demo.rate
    echo(f"  manual tour: {len(truth)} ticks ({len(truth) * dt:.0f} s), legs "
         + ", ".join(f"{lab} {first * dt:.0f}-{(first + n) * dt:.0f} s" for lab, first, n in legs))
    echo(f"  right context on {right:.1%} of the ticks with a demonstrated behavior; recognition error {err:.3f} "
         f"(the {layer} layer)")
    figure = None
    if plots:
        figure = _plot_tour(folder.file("tour-responsibility.png"), lam, contexts, legs, dt)
        echo(f"  figure {figure}")
    save_demonstrations(folder.file("tour.npz"), [demo])
    return {"ticks": len(truth), "seconds": len(truth) * dt, "legs": legs, "right_share": right,
            "recognition_error": err, "recognized_by": layer, "figure": None if figure is None else figure.name}


def _plot_tour(path: Path, lam: np.ndarray, contexts: list[str], legs: list[list[Any]], dt: float) -> Path:
    """Responsibilities over the tour, the teacher's behavior shaded in its context's colour."""
    plt = report._pyplot()
    colours = {c: f"C{k}" for k, c in enumerate(contexts)}
    t = np.arange(lam.shape[0]) * dt
    fig, ax = plt.subplots(figsize=(9, 3.4))
    for label, first, n in legs:
        if label in colours:
            ax.axvspan(first * dt, (first + n) * dt, color=colours[label], alpha=0.15, linewidth=0)
        else:
            ax.axvspan(first * dt, (first + n) * dt, color="0.85", alpha=0.5, linewidth=0)
    for k, name in enumerate(contexts):
        ax.plot(t, lam[:, k], color=colours[name], label=name, linewidth=1.2)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("responsibility λ")
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlim(0, t[-1] if len(t) else 1)
    ax.legend(loc="upper right", fontsize=8)
    return report._finish(plt, fig, ax, "Manual tour (Paper VII section 6.2): responsibilities, the teacher's "
                          "behavior shaded (grey: none)", path)


def clamped_available() -> bool:
    """Whether the clamped context layer and ``apartment_stack(context=...)`` are there."""
    import inspect

    from hpsl.experiments import apartment_stack

    try:
        from hpsl.layers import ClampedContextLayer  # noqa: F401
    except ImportError:
        return False
    return "context" in inspect.signature(apartment_stack).parameters


def cases() -> tuple[Case, ...]:
    """The paper's ten cases, and the clamped ones where the clamped layer exists."""
    return PAPER_CASES + (CLAMPED_CASES if clamped_available() else ())


def case_stack(contexts: str, clamp: str | None, seed: int, strategy: str = "contexts") -> Any:
    """The untrained stack of a case: ``apartment_stack`` (with the observation layer's
    ``strategy``), with the context layer clamped to ``clamp`` for the clamped cases."""
    from hpsl.experiments import apartment_stack

    if contexts == "clamped":
        from hpsl.layers import ClampedContextLayer

        return apartment_stack(seed=seed, strategy=strategy,
                               context=ClampedContextLayer(responsibilities={clamp: 1.0}))
    return apartment_stack(seed=seed, strategy=strategy)


def _one_label(case: Case) -> str:
    """The one context's name when a case merges its training set: "ToTV+Wake", "all"."""
    return "+".join(case.training) if len(case.training) < 4 else "all"


def _seed(seed: int, *key: int) -> int:
    return int(np.random.SeedSequence([seed, *key]).generate_state(1)[0])


def outcome(record: dict[str, Any]) -> str:
    """"TV", "kitchen" (the first of the two the robot arrived at) or "fail"."""
    for a in record["arrivals"]:
        if a["region"] in OUTCOME_REGIONS:
            return OUTCOME_REGIONS[a["region"]]
    return "fail"


def summarise(case: Case, records: list[dict[str, Any]]) -> dict[str, Any]:
    """The table row's figures for one case."""
    outcomes = Counter(outcome(r) for r in records)
    ticks = [r["goal_tick"] for r in records if r["goal_reached"]]
    return {"case": case.name, "runs": len(records), "TV": outcomes["TV"], "kitchen": outcomes["kitchen"],
            "fail": outcomes["fail"], "goal": sum(r["goal_reached"] for r in records),
            "stopped": sum(r["stopped_at_goal"] for r in records),
            "bumps": float(np.mean([r["bumps"] for r in records])),
            "bumped_runs": sum(r["bumps"] > 0 for r in records),
            "coverage": float(np.mean([r["coverage"] for r in records])),
            "goal_tick_median": float(np.median(ticks)) if ticks else None}


def run(*, quick: bool = False, workers: int | None = None, engine: str = "process",
        out: str | Path = "hpsl-out/experiments/control-recognition", seed: int = 0,
        strategy: str = "contexts", echo: Printer = print) -> dict[str, Any]:
    """Run the cases; write the run folder ``out``; return the rows of the table.

    ``strategy``: the observation layer's match-set rule (``"contexts"``, the controller
    preset's; ``"paper7"``, Paper VII's literal rule, under which λ does not steer).

    ``quick``: the fake world, one demonstration per behavior, 2 runs per case of
    300 ticks (600 for Serve's lap): a check that everything works, not a result.
    """
    from hpsl.robots import KompaiLike
    from hpsl.teacher import apartment_behaviors
    from hpsl.worlds.builtin import apartment

    t_start = time.perf_counter()
    folder = RunFolder(out, NAME, echo)
    sim = "fake" if quick else "dart"
    demos_per_behavior = 1 if quick else 10
    runs = 2 if quick else 20
    # measured (DART, seed 0): ToTV demonstrations last 295-377 ticks, Wake 302-326,
    # ToKitchen 565-641, Serve 1420-1548; from the bed to the TV is Wake then ToTV
    ticks = {"TV": 300, "kitchen": 300, "lap": 600} if quick else {"TV": 1200, "kitchen": 1200, "lap": 2000}
    description = apartment()
    world = description.to_json()
    robot = KompaiLike()
    all_cases = cases()
    if not clamped_available():
        echo("clamped cases skipped: hpsl.layers.ClampedContextLayer / apartment_stack(context=) not there")
    behaviors = apartment_behaviors()
    behaviors = {name: behaviors[name] for name in BEHAVIORS}
    echo(f"{NAME}{' (quick)' if quick else ''}: {len(all_cases)} cases x {runs} runs, "
         f"{'DART' if sim == 'dart' else 'fake world'}, seed {seed}")

    # start poses: drawn in each start area around its nominal heading, shared by the
    # cases that start there (the cases are compared on the same starts)
    starts: dict[str, list[tuple[float, float, float]]] = {}
    for area in sorted({c.start for c in all_cases}, key=lambda a: (len(a), a)):
        nominal = float(description.resolve_start(area)[2])
        starts[area] = draw_starts(description, area, runs, _seed(seed, 1, zlib.crc32(area.encode())), heading=nominal,
                                   jitter=0.2, radius=robot.radius, height=robot.height)

    with phase(folder, "demonstrations", echo):
        demos = demonstrate(behaviors, demos_per_behavior, seed=seed, sim=sim, world=world,
                            workers=workers, engine=engine, progress=echo)
    demo_file = save_demonstrations(folder.file("demonstrations.npz"), demos)
    jobs: dict[str, StackJob] = {}
    for case in all_cases:
        if case.stack_name not in jobs:
            jobs[case.stack_name] = StackJob(
                f"{__name__}:case_stack", {"contexts": case.contexts, "clamp": case.clamp, "seed": seed,
                                           "strategy": strategy},
                str(demo_file), case.training, str(folder.file(f"stacks/{case.stack_name}.npz")),
                relabel=_one_label(case) if case.contexts == "one" else None)
    with phase(folder, "training", echo):
        stacks = dict(zip(jobs, train_stacks(list(jobs.values()), workers=workers, engine=engine, echo=echo)))

    trials: list[Trial] = []
    for ci, case in enumerate(all_cases):
        for j in range(runs):
            trials.append(Trial(str(folder.path / "stacks" / f"{case.stack_name}.npz"), world,
                                starts[case.start][j], seed=_seed(seed, 2, ci, j), ticks=ticks[case.goal],
                                goal=GOALS[case.goal], sim=sim, case=case.name))
    with phase(folder, "trials", echo):
        records = run_trials(trials, workers=workers, engine=engine, progress=echo,
                             every=max(1, len(trials) // 20))

    by_case = {c.name: [r for r in records if r["case"] == c.name] for c in all_cases}
    rows = [summarise(c, by_case[c.name]) for c in all_cases]
    plots = report.plots_available(echo)
    with phase(folder, "manual tour", echo):
        tour = manual_tour(folder, folder.path / "stacks" / "all-separate.npz", sim=sim, seed=seed, echo=echo,
                           plots=plots)

    config = {"quick": quick, "seed": seed, "sim": sim, "demonstrations_per_behavior": demos_per_behavior,
              "runs_per_case": runs, "ticks": ticks, "behaviors": list(BEHAVIORS), "preset": "controller",
              "strategy": strategy, "timing": "change", "teacher_seed": seed, "stack_seed": seed,
              "goals": {k: g.to_json() for k, g in GOALS.items()},
              "cases": [{**attrs.asdict(c), "stack": stacks[c.stack_name]["file"]} for c in all_cases],
              "stacks": stacks, "starts": starts,
              "trial_seeds": {c.name: [t.seed for t in trials if t.case == c.name] for c in all_cases},
              "stop_rule": "goal region at the last tick, < 0.1 m of path over the last 40 ticks",
              "tour": {"seed": _seed(seed, 3), "start": "7", "stack": "stacks/all-separate.npz",
                       "legs": [[lab, first, n] for lab, first, n in tour["legs"]]}}
    folder.write_config(config)
    folder.write_trials(records)
    header = ["case", "trained on", "start", "runs", "reached TV", "reached kitchen", "fail",
              "reached goal", "stopped at goal", "bumps/run (runs with any)", "goal tick (median)", "paper TV/kitchen/fail"]
    table_rows = []
    for c, row in zip(all_cases, rows):
        median = "-" if row["goal_tick_median"] is None else f"{row['goal_tick_median']:.0f}"
        table_rows.append([c.name, c.label, c.start, row["runs"], row["TV"], row["kitchen"], row["fail"],
                           row["goal"], row["stopped"], f"{row['bumps']:.1f} ({row['bumped_runs']})", median, c.paper or "-"])
    notes = [f"{runs} runs per case, {'DART' if sim == 'dart' else 'fake world'}, "
             f"{demos_per_behavior} demonstrations per behavior, seed {seed}; ticks per run "
             + ", ".join(f"{k} {v}" for k, v in ticks.items()) + " (20 Hz).",
             "reached TV / kitchen: the first of areas 1 and 2 the robot arrived at (fail: neither); "
             "the paper's 2(12) is kitchen the demonstrated way (12 any way).",
             "reached goal: the case's goal the demonstrated way (TV; kitchen without passing 8; "
             "Serve's lap 2 -> 8 -> 2); stopped: in the goal at the end, < 0.1 m moved over the last 40 ticks.",
             "bumps: ticks in contact with a wall or furniture (a robot stuck against one for the rest "
             "of the run scores about a thousand)."]
    notes.append(f"manual tour (section 6.2, all four as contexts, replayed): {tour['ticks']} ticks "
                 f"({tour['seconds']:.0f} s); the right context on {tour['right_share']:.1%} of the ticks of "
                 f"a demonstrated behavior, recognition error {tour['recognition_error']:.3f} "
                 "(figure tour-responsibility.png).")
    if any(c.contexts == "clamped" for c in all_cases):
        notes.append("C1, C2 (not in the paper): all four behaviors as contexts, the context layer "
                     "clamped to one behavior, from area 6.")
    folder.write_table("Paper VII table 1: control and recognition"
                       + (" (quick check, not a result)" if quick else ""),
                       markdown_table(header, table_rows), notes)

    with phase(folder, "figures and recordings", echo):
        colours = {"TV": "tab:blue", "kitchen": "tab:green", "fail": "tab:red"}
        if plots:
            for c in all_cases:
                report.plot_paths(folder.file(f"paths-case-{c.name}.png"), description, by_case[c.name],
                                      f"case {c.name} ({c.label}) from {c.start}: "
                                      f"{rows[all_cases.index(c)]['goal']}/{runs} reached the goal",
                                      colour_of=lambda r: colours[outcome(r)],
                                      legend={"arrived at the TV first": colours["TV"],
                                              "arrived at the kitchen first": colours["kitchen"],
                                              "reached neither": colours["fail"]})
            echo(f"  figures {folder.path}/paths-case-*.png")
        for name in REPRESENTATIVE:
            if name not in by_case:
                continue
            k = next(i for i, t in enumerate(trials) if t.case == name)
            rerun_representative(folder, trials[k], records[k], f"case-{name}-run-0", echo,
                                 lam_figure=True, plots=plots)
    wall = time.perf_counter() - t_start
    folder.finish(workers=workers, engine=engine, wall_s=round(wall, 3), trials=len(trials))
    echo(f"run folder {folder.path} ({wall:.1f} s)")
    return {"rows": rows, "records": records, "tour": tour, "folder": str(folder.path)}
