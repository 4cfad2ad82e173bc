"""The default ``hpsl`` job: learn, recognize and reproduce Paper VII's four behaviors.

:func:`apartment_job` is what ``hpsl`` (and ``hpsl apartment``) runs: a scripted
teacher demonstrates ToTV, Wake, ToKitchen and Serve in the apartment; a two-layer
stack learns them as contexts, recognizes held-out demonstrations, and drives the robot
from several starts, writing rerun recordings. ``hpsl experiment apartment`` runs the
same job into a run folder; its ``--quick`` form is the fake world, one demonstration
per behavior and one short run.
"""

from __future__ import annotations

import time
from collections import Counter
from pathlib import Path
from typing import Any, Callable

import numpy as np

from hpsl.experiments.trials import Goal, judge as judge_run

__all__ = ["apartment_job", "run", "SUMMARY"]

SUMMARY = "the default hpsl job: learn, recognize and reproduce the four apartment behaviors"
Printer = Callable[[str], None]


def _regions_visited(description: Any, poses: np.ndarray) -> list[str]:
    """Named regions the path passes through, in order, without repeats in a row."""
    seen: list[str] = []
    for x, y, _ in poses:
        r = description.region_at(float(x), float(y))
        if r is not None and (not seen or seen[-1] != r):
            seen.append(r)
    return seen


#: The goal of each behavior, the way the teacher demonstrated it (Wake hands over in the
#: corridor without stopping; see :func:`hpsl.teacher.apartment_behaviors`).
GOALS = {"ToTV": Goal("1"), "Wake": Goal("5"), "ToKitchen": Goal("2", avoid=("8",)),
         "Serve": Goal("2", via=("8",))}


def _goal_text(run: dict[str, Any], label: dict[str, str]) -> str:
    """Whether the run reached the goal of the behavior it mostly showed, when, and stopped there."""
    if run["goal"] is None:
        return "no goal (no behavior recognized)"
    where = f"goal {run['goal']} ({label[run['goal']]})"
    if not run["goal_reached"]:
        return f"{where} not reached"
    stop = "stopped there" if run["stopped_at_goal"] else \
        ("passed through, as demonstrated" if run["dominant"] == "Wake" else "did not stop there")
    return f"{where} reached at {run['goal_time']:.1f} s, {stop}"


def _save_or_rescue(path: Path, demos: list[Any]) -> Path:
    """Save the demonstrations; if that fails, save them elsewhere and say where in the error."""
    from hpsl.demos import rescue_demonstrations, save_demonstrations

    try:
        return save_demonstrations(path, demos)
    except OSError as exc:
        rescued = rescue_demonstrations(path, demos)
        kept = f"they were saved to {rescued} instead" if rescued else "they could not be saved anywhere"
        raise OSError(exc.errno, f"could not save the {len(demos)} demonstrations to {path} "
                                 f"({exc.strerror or exc}); {kept}") from exc


def _replay(stack: Any, events: np.ndarray, layout: Any, rate: float, seed: int) -> dict[str, Any]:
    """Recognition of one recorded demonstration: the recognition layer's per-tick output
    (the context layer's where the stack has no recognition layer), and the context layer's λ."""
    from hpsl.stack import Replay

    res = stack.run(Replay(events, layout=layout, dt=1.0 / rate), len(events), seed=seed)
    layer = "recognition" if "recognition" in res.responsibility else "context"
    return {"layer": layer, "dominant": res.dominant(layer), "contexts": res.contexts[layer],
            "responsibility": res.responsibility[layer], "control": res.responsibility["context"],
            "control_contexts": res.contexts["context"]}


def _drive(stack: Any, sim: str, description: Any, world_seed: int, ticks: int, seed: int,
           start: str, rrd: str | None) -> dict[str, Any]:
    """One closed-loop run from ``start``, judged as the job prints it."""
    from hpsl.experiments.trials import make_world

    sinks = []
    if rrd is not None:
        from hpsl.viz import RerunSink
        sinks = [RerunSink(rrd, name=f"hpsl apartment: from {start} (seed {seed})")]
    t1 = time.perf_counter()
    env = make_world(sim, description, world_seed)
    res = stack.run(env, ticks=ticks, seed=seed, start=start, sinks=sinks)
    dominant = Counter(res.dominant("context")).most_common(1)[0][0]
    travelled = float(np.linalg.norm(np.diff(res.poses[:, :2], axis=0), axis=1).sum())
    goal = GOALS.get(dominant)
    judged = judge_run(description, res.poses, goal)
    return {"start": start, "visited": _regions_visited(description, res.poses),
            "end": description.region_at(*res.poses[-1, :2]),
            "bumps": res.bumps, "trust": float(res.trust.mean()),
            "coverage": float(np.mean(res.trust > 0)), "dominant": dominant,
            "goal": goal.region if goal else None, "goal_reached": judged["goal_reached"],
            "goal_time": None if judged["goal_tick"] is None else judged["goal_tick"] * env.dt,
            "stopped_at_goal": judged["stopped_at_goal"],
            "travelled": travelled, "recording": rrd, "seconds": time.perf_counter() - t1}


def _stack_task(task: tuple) -> dict[str, Any]:
    """A replay or a run in a worker process, on the stack file the job saved."""
    from hpsl.experiments.trials import _description, _stack

    kind, stack_path, args = task
    stack = _stack(stack_path)
    if kind == "replay":
        return _replay(stack, *args)
    sim, world, *rest = args
    return _drive(stack, sim, _description(world), *rest)


def apartment_job(*, sim: str = "dart", demos_per_behavior: int = 10, ticks: int = 900,
                  starts: tuple[str, ...] = ("4", "6", "10", "7"), out: str | Path = "hpsl-out",
                  seed: int = 0, preset: str = "controller", timing: str = "change",
                  rerun: bool = True, echo: Printer = print, workers: int | None = None,
                  stack: Any = None) -> dict[str, Any]:
    """Learn ToTV, Wake, ToKitchen and Serve from demonstrations, recognize and reproduce them.

    Parameters
    ----------
    sim
        ``"dart"`` (DART physics) or ``"fake"`` (the pure-numpy world).
    demos_per_behavior
        Teacher demonstrations per behavior (Paper VII: 10).
    ticks
        Control steps of each closed-loop run (20 Hz).
    starts
        Apartment areas the closed-loop runs start from.
    out
        Folder for the demonstrations file, the trained stack and the rerun recordings.
    preset
        ``"controller"`` (the SPEC's controller preset for the observation layer) or
        ``"paper"`` (the papers' defaults: min conjunction, no floor).
    timing
        ``"change"``: train on the events where the action changes or the observation
        leaves its cone (SPEC section 6), keeping each demonstration's final stop;
        ``"fixed"``: train on every 20 Hz event. At a fixed rate a teacher's hesitation
        is a run of identical events PSL cannot count, and the robot can get stuck
        predicting its own standstill. The runs are at 20 Hz either way.
    rerun
        Write one ``.rrd`` recording per closed-loop run.
    workers
        Processes for the demonstrations, the recognition replays and the closed-loop
        runs (default: one per core); training stays in this process. Any count gives
        the same result: each demonstration and run depends on its own seed only.
    stack
        An untrained :class:`hpsl.Stack` to train and run instead of
        ``apartment_stack(preset, timing=timing)`` (``hpsl apartment --stack SPEC.json``);
        ``preset`` and ``timing`` then do not apply. Its layers and modules must be
        registered (:mod:`hpsl.registry`): the workers load it from ``stack.npz``.

    Returns
    -------
    dict
        ``recognition`` (behavior -> share of ticks the right context dominated),
        ``recognition_error`` (both of the recognition layer where the stack has one,
        ``recognized_by`` names the layer), ``control_recognition_error`` (the same for
        the context layer's λ, which steers), ``runs`` (one dict per start), ``library_size``.
    """
    from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
    import multiprocessing

    from hpsl.demos import events_on_change
    from hpsl.experiments import apartment_stack
    from hpsl.experiments.trials import default_workers, demonstrate
    from hpsl.psl import recognition_error, template
    from hpsl.teacher import Teacher, apartment_behaviors
    from hpsl.worlds import FakeWorld
    from hpsl.worlds.builtin import apartment

    if sim not in ("dart", "fake"):
        raise ValueError(f"sim must be 'dart' or 'fake', got {sim!r}")
    if preset not in ("controller", "paper"):
        raise ValueError(f"preset must be 'controller' or 'paper', got {preset!r}")
    if timing not in ("change", "fixed"):
        raise ValueError(f"timing must be 'change' or 'fixed', got {timing!r}")
    if demos_per_behavior < 1 or ticks < 1:
        raise ValueError("demos_per_behavior and ticks must be >= 1")
    if workers is None:
        workers = default_workers()
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be a positive int, got {workers!r}")
    description = apartment()
    for s in starts:
        description.resolve_start(s)  # an unknown start is an error now, not after training
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)

    def world(world_seed: int):
        if sim == "dart":
            from hpsl.worlds.dart import DartWorld
            return DartWorld(description, seed=world_seed)
        return FakeWorld(description, seed=world_seed)

    behaviors = apartment_behaviors()
    where = f"{workers} worker processes" if workers > 1 else "in this process"
    echo(f"hpsl apartment job: {len(behaviors)} behaviors x {demos_per_behavior} demonstrations "
         f"({'DART' if sim == 'dart' else 'fake world'}), seed {seed}")
    # One pool for every phase, so workers start (and import DART) once. spawn: a forked
    # child would inherit DART's and rerun's threads in whatever state they were.
    pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) \
        if workers > 1 else None
    try:
        # 1. the teacher demonstrates (in the workers: each demonstration depends on its
        #    seed only), and here meanwhile once more for recognition (another teacher seed)
        t0 = time.perf_counter()

        def held_out() -> list[Any]:
            judge = Teacher(world(seed + 1000), seed=seed + 1000)
            return [judge.demonstrate(behavior) for behavior in behaviors.values()]

        def training_demos() -> list[Any]:
            return demonstrate(behaviors, demos_per_behavior, seed=seed, sim=sim,
                               world=description.to_json(), executor=pool, workers=1, progress=None)

        if pool is None:
            demos, tests = training_demos(), held_out()
        else:
            with ThreadPoolExecutor(1) as waiting:
                pending = waiting.submit(training_demos)
                tests = held_out()
                demos = pending.result()
        for name in behaviors:
            batch = [d for d in demos if d.label == name]
            secs = sum(len(d.events) for d in batch) / batch[0].rate
            echo(f"  demonstrated {name:9s}: {len(batch)} runs, {secs:6.1f} s of robot time")
        demo_path = _save_or_rescue(out / "demonstrations.npz", demos)
        echo(f"  saved {len(demos)} demonstrations to {demo_path} (the teacher took "
             f"{time.perf_counter() - t0:.1f} s, {where})")

        # 2. the stack learns them, one context per behavior (the timing lives in the stack)
        given = stack is not None
        if not given:
            stack = apartment_stack(preset, timing=timing)
        t0 = time.perf_counter()
        kept = sum(len(events_on_change(d, keep_last=True).events) for d in demos) if timing == "change" \
            else sum(len(d.events) for d in demos)
        total = sum(len(d.events) for d in demos)
        which = f"{kept} of {total} events (where something changes)" if timing == "change" else f"{total} events"
        if given:
            echo(f"training the given {len(stack.layers)}-layer stack on {total} recorded events ...")
        else:
            beside = " and a recognition layer beside them" if "recognition" in {n.name for n in stack.layers} else ""
            echo(f"training a 2-layer stack ({preset} preset){beside} on {which} ...")
        stack.train(demos)
        library = len(stack.state("observation").backend)
        stack_path = out / "stack.npz"
        stack.save(stack_path)
        echo(f"  trained in {time.perf_counter() - t0:.1f} s; library {library} hypotheses; saved to {stack_path}")

        # 3. recognition of the held-out demonstrations (replayed, no control) and 4. the
        #    closed loop, the stack driving the robot: side by side in the workers
        stale = [p for p in out.glob("run-from-*.rrd") if p.is_file()]
        for p in stale:  # recordings of an earlier run would sit beside this run's as if they were its own
            p.unlink()
        t0 = time.perf_counter()
        tasks = [("replay", (d.events, d.layout, d.rate, seed)) for d in tests]
        tasks += [("drive", (sim, seed + 2000 + k, ticks, seed, start,
                             str(out / f"run-from-{start}.rrd") if rerun else None))
                  for k, start in enumerate(starts)]
        if pool is None:
            done = [_replay(stack, *args) if kind == "replay" else _drive(stack, args[0], description, *args[1:])
                    for kind, args in tasks]
        else:
            world_json = description.to_json()
            sent = [(kind, str(stack_path), args if kind == "replay" else (args[0], world_json, *args[1:]))
                    for kind, args in tasks]
            length = [len(args[0]) if kind == "replay" else ticks for kind, args in tasks]
            futures = {i: pool.submit(_stack_task, sent[i])  # the longest first
                       for i in sorted(range(len(sent)), key=lambda i: -length[i])}
            done = [futures[i].result() for i in range(len(sent))]
    finally:
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)

    replays = done[:len(tests)]
    by = replays[0]["layer"] if replays else "context"
    echo(f"recognizing held-out demonstrations (replayed, no control; the {by} layer):")
    recognition: dict[str, float] = {}
    lam_all, truth_all, control_all = [], [], []
    for name, rec in zip(behaviors, replays):
        dominant = rec["dominant"]
        recognition[name] = float(np.mean([c == name for c in dominant]))
        lam_all.append(rec["responsibility"])
        truth_all.append(template([name] * len(dominant), rec["contexts"]))
        control_all.append((rec["control"], template([name] * len(dominant), rec["control_contexts"])))
        first = next((t for t in range(len(dominant)) if all(c == name for c in dominant[t:])), None)
        settle = f"for good after {first} ticks" if first is not None else "not for good"
        echo(f"  {name:9s}: right context on {recognition[name]:6.1%} of {len(dominant)} ticks, {settle}")
    rec_err = recognition_error(np.vstack(lam_all), np.vstack(truth_all))
    control_err = recognition_error(np.vstack([c for c, _ in control_all]), np.vstack([t for _, t in control_all]))
    b = len(behaviors)
    steer = f"; the context layer's λ, which steers: {control_err:.3f}" if by != "context" else ""
    echo(f"  recognition error {rec_err:.3f} (uniform guess {2 * (b - 1) / b**2:.3f}{steer})")

    echo(f"driving the robot from {len(starts)} starts, {ticks} ticks ({ticks / demos[0].rate:g} s) each "
         "(context recognized online):")
    if stale:
        echo(f"  removed {len(stale)} recording(s) of an earlier run from {out}")
    runs = []
    label = {r.name: r.label for r in description.regions}
    for run in done[len(tests):]:
        secs = run.pop("seconds")
        runs.append(run)
        path = " -> ".join(f"{v} ({label[v]})" for v in run["visited"]) or "(no named area)"
        echo(f"  from {run['start']:>2}: {path}")
        echo(f"        mostly '{run['dominant']}'; {_goal_text(run, label)}; {run['travelled']:.1f} m, "
             f"{run['bumps']} bumps, coverage {run['coverage']:.0%} (took {secs:.1f} s)")
    echo("  (coverage: the share of ticks on which the observation layer had a trusted prediction, trust > 0; "
         "the arbiter still chooses what drives: the inverse, the view seeker or the reactive fallback)")
    echo(f"  recognizing and driving took {time.perf_counter() - t0:.1f} s ({where})")
    if rerun:
        echo(f"recordings: {out}/run-from-*.rrd  (open with: rerun {out}/run-from-{starts[0]}.rrd; "
             f"without a display: rerun --web-viewer {out}/run-from-{starts[0]}.rrd)")
    return {"recognition": recognition, "recognition_error": rec_err, "recognized_by": by,
            "control_recognition_error": control_err, "runs": runs, "library_size": library}


#: What ``--seeds`` pools (:mod:`hpsl.experiments.seeds`): the held-out recognition error
#: of the recognition layer and of the steering context layer, one figure per seed.
SCALARS = {
    "held-out recognition error (recognition layer)": lambda res: res["recognition_error"],
    "held-out recognition error (context layer, steers)": lambda res: res["control_recognition_error"],
}


def run(*, quick: bool = False, workers: int | None = None, engine: str = "process",
        out: str | Path = "hpsl-out/experiments/apartment", seed: int = 0,
        echo: Printer = print) -> dict[str, Any]:
    """The apartment job into the run folder ``out``, over ``workers`` processes (the
    ``process`` engine whatever ``engine`` says: it is noted, not used).
    Writes ``config.json``, ``table.md`` and ``run.json`` into the run folder ``out``.
    """
    from hpsl.experiments.report import RunFolder, markdown_table

    t0 = time.perf_counter()
    folder = RunFolder(out, "apartment", echo)
    params = dict(sim="fake", demos_per_behavior=1, ticks=120, starts=("4",)) if quick else \
        dict(sim="dart", demos_per_behavior=10, ticks=900, starts=("4", "6", "10", "7"))
    params.update(seed=seed, preset="controller", timing="change", rerun=True)
    result = apartment_job(out=folder.path, echo=echo, workers=workers, **params)
    folder.write_config({"quick": quick, **params})
    rows = [[r["start"], " -> ".join(r["visited"]) or "-", r["end"] or "-", f"{r['travelled']:.1f}",
             r["bumps"], f"{r['coverage']:.0%}", r["dominant"]] for r in result["runs"]]
    rec = [f"{name} {share:.1%}" for name, share in result["recognition"].items()]
    folder.write_table("The apartment job" + (" (quick check, not a result)" if quick else ""),
                       markdown_table(["start", "areas visited", "end", "m travelled", "bumps",
                                       "coverage", "mostly"], rows),
                       [f"recognition of held-out demonstrations: {', '.join(rec)}; error "
                        f"{result['recognition_error']:.3f}", f"library {result['library_size']} hypotheses"])
    folder.finish(workers=workers, engine=engine, wall_s=round(time.perf_counter() - t0, 3),
                  note="a process pool whatever the engine; training in this process")
    return {**result, "folder": str(folder.path)}
