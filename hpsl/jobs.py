"""The jobs behind the ``hpsl`` command: each prints a report and returns its figures.

- :func:`apartment_job` (the default job): a scripted teacher demonstrates the four
  Paper VII behaviors in the apartment; a two-layer stack learns them as contexts,
  recognizes held-out demonstrations, and drives the robot from several starts,
  writing rerun recordings.
- :func:`corridor_recognition_job`: Paper V's recognition of the load-transport-unload
  task by PSLE and PSLH comparison, with the Khepera-like robot in the corridor world.
- :func:`sine_job`: Paper IV's Case 3 and a small fuzzy recognition example.
"""

from __future__ import annotations

import time
from collections import Counter
from pathlib import Path
from typing import Any, Callable

import numpy as np

Printer = Callable[[str], None]


def _regions_visited(description: Any, poses: np.ndarray) -> list[str]:
    """Named regions the path passes through, in order, without repeats in a row."""
    seen: list[str] = []
    for x, y, _ in poses:
        r = description.region_at(float(x), float(y))
        if r is not None and (not seen or seen[-1] != r):
            seen.append(r)
    return seen


def apartment_job(*, sim: str = "dart", demos_per_behavior: int = 10, ticks: int = 900,
                  starts: tuple[str, ...] = ("4", "6", "10", "7"), out: str | Path = "hpsl-out",
                  seed: int = 0, preset: str = "controller", timing: str = "change",
                  rerun: bool = True, echo: Printer = print) -> dict[str, Any]:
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
        Folder for the demonstrations file and the rerun recordings.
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

    Returns
    -------
    dict
        ``recognition`` (behavior -> share of ticks the right context dominated),
        ``recognition_error``, ``runs`` (one dict per start), ``library_size``.
    """
    from hpsl.demos import events_on_change, save_demonstrations
    from hpsl.experiments import apartment_stack
    from hpsl.psl import recognition_error, template
    from hpsl.stack import Replay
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
    echo(f"hpsl apartment job: {len(behaviors)} behaviors x {demos_per_behavior} demonstrations "
         f"({'DART' if sim == 'dart' else 'fake world'}), seed {seed}")

    # 1. the teacher demonstrates
    t0 = time.perf_counter()
    teacher = Teacher(world(seed), seed=seed)
    demos = []
    for name, behavior in behaviors.items():
        t1 = time.perf_counter()
        batch = teacher.demonstrations(behavior, n=demos_per_behavior)
        demos += batch
        secs = sum(len(d.events) for d in batch) / batch[0].rate
        echo(f"  demonstrated {name:9s}: {len(batch)} runs, {secs:6.1f} s of robot time "
             f"({time.perf_counter() - t1:.1f} s)")
    demo_path = save_demonstrations(out / "demonstrations.npz", demos)
    echo(f"  saved {len(demos)} demonstrations to {demo_path} ({time.perf_counter() - t0:.1f} s)")

    # 2. the stack learns them, one context per behavior (the timing lives in the stack)
    stack = apartment_stack(preset, timing=timing)
    t0 = time.perf_counter()
    kept = sum(len(events_on_change(d, keep_last=True).events) for d in demos) if timing == "change" \
        else sum(len(d.events) for d in demos)
    total = sum(len(d.events) for d in demos)
    which = f"{kept} of {total} events (where something changes)" if timing == "change" else f"{total} events"
    echo(f"training a 2-layer stack ({preset} preset) on {which} ...")
    stack.train(demos)
    library = len(stack.state("observation").backend)
    echo(f"  trained in {time.perf_counter() - t0:.1f} s; library {library} hypotheses")

    # 3. recognition of held-out demonstrations (another teacher seed)
    echo("recognizing held-out demonstrations (replayed, no control):")
    judge = Teacher(world(seed + 1000), seed=seed + 1000)
    recognition: dict[str, float] = {}
    lam_all, truth_all = [], []
    for name, behavior in behaviors.items():
        d = judge.demonstrate(behavior)
        res = stack.run(Replay(d.events, layout=d.layout, dt=1.0 / d.rate), len(d.events), seed=seed)
        dominant = res.dominant("context")
        recognition[name] = float(np.mean([c == name for c in dominant]))
        contexts = res.contexts["context"]
        lam_all.append(res.responsibility["context"])
        truth_all.append(template([name] * len(dominant), contexts))
        first = next((t for t in range(len(dominant)) if all(c == name for c in dominant[t:])), None)
        settle = f"for good after {first} ticks" if first is not None else "not for good"
        echo(f"  {name:9s}: right context on {recognition[name]:6.1%} of {len(dominant)} ticks, {settle}")
    rec_err = recognition_error(np.vstack(lam_all), np.vstack(truth_all))
    b = len(behaviors)
    echo(f"  recognition error {rec_err:.3f} (uniform guess {2 * (b - 1) / b**2:.3f})")

    # 4. closed loop: the stack drives the robot
    echo(f"driving the robot from {len(starts)} starts, {ticks} ticks each (context recognized online):")
    runs = []
    for k, start in enumerate(starts):
        sinks = []
        rrd = None
        if rerun:
            from hpsl.viz import RerunSink
            rrd = out / f"run-from-{start}.rrd"
            sinks = [RerunSink(rrd)]
        t1 = time.perf_counter()
        res = stack.run(world(seed + 2000 + k), ticks=ticks, seed=seed, start=start, sinks=sinks)
        visited = _regions_visited(description, res.poses)
        dominant = Counter(res.dominant("context")).most_common(1)[0][0]
        travelled = float(np.linalg.norm(np.diff(res.poses[:, :2], axis=0), axis=1).sum())
        run = {"start": start, "visited": visited, "end": description.region_at(*res.poses[-1, :2]),
               "bumps": res.bumps, "trust": float(res.trust.mean()),
               "coverage": float(np.mean(res.trust > 0)), "dominant": dominant,
               "travelled": travelled, "recording": str(rrd) if rrd else None}
        runs.append(run)
        label = {r.name: r.label for r in description.regions}
        path = " -> ".join(f"{v} ({label[v]})" for v in visited) or "(no named area)"
        echo(f"  from {start:>2}: {path}; {travelled:.1f} m, {res.bumps} bumps, coverage "
             f"{run['coverage']:.0%}, mostly '{dominant}' ({time.perf_counter() - t1:.1f} s)")
    if rerun:
        echo(f"recordings: {out}/run-from-*.rrd  (open with: rerun {out}/run-from-{starts[0]}.rrd)")
    return {"recognition": recognition, "recognition_error": rec_err, "runs": runs,
            "library_size": library}


def corridor_recognition_job(*, demos_per_skill: int = 10, tests: int = 10, nu: int = 10,
                             seed: int = 0, echo: Printer = print) -> dict[str, Any]:
    """Recognize the skills of load-transport-unload with PSLE and PSLH (Paper V, Table I).

    The scripted teacher demonstrates Load, Corridor and Unload separately
    (``demos_per_skill`` each) with the Khepera-like robot in the fake corridor world;
    the discrete run of each demonstration (``KheperaLike.symbols``) trains one
    DiscretePSL per skill (PSLE) and one for all (PSLH). Then ``tests`` demonstrations
    of the whole task are recognized symbol by symbol over a window of ``nu`` and
    compared with the teacher's per-step labels (the template). Returns the mean
    recognition error of each method and the per-test figures.
    """
    from hpsl.psl import (DiscretePSL, psle_responsibilities, pslh_responsibilities,
                          recognition_error, template)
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
    errors: dict[str, list[float]] = {"PSLE": [], "PSLH": []}
    for d in whole:
        seq = robot.symbols(d.events)
        # the run is y_0, u_1, y_1, ...: u_t and y_t both belong to step t
        labels = [d.step_labels[0]] + [lab for lab in d.step_labels[1:] for _ in (0, 1)]
        truth = template([names[lab] for lab in labels], skills)
        errors["PSLE"].append(recognition_error(psle_responsibilities(alone, seq, nu=nu), truth))
        errors["PSLH"].append(recognition_error(pslh_responsibilities(together, runs, seq, nu=nu), truth))
    b = len(skills)
    echo(f"  recognition error over {tests} runs (window nu = {nu}; uniform guess "
         f"{2 * (b - 1) / b**2:.3f}; Paper V: PSLH 0.147, PSLE 0.217):")
    for method, errs in errors.items():
        echo(f"    {method}: {np.mean(errs):.3f} (runs {min(errs):.3f}-{max(errs):.3f})")
    return {"errors": {m: float(np.mean(e)) for m, e in errors.items()}, "per_run": errors}


def _plot_case3(path: Path, curves: dict[str, Any]) -> None:
    """Accumulated errors and library size per step (Paper IV figure 3) as a rerun recording."""
    from hpsl.errors import require

    rr = require("rerun", "rerun-sdk", "writing the Case 3 curves")
    rec = rr.RecordingStream("hpsl-sine", recording_id="hpsl-sine")
    rec.save(str(path))
    for name, trace in curves.items():
        steps = rr.TimeColumn("tick", sequence=np.arange(len(trace)))
        rec.send_columns(f"accumulated_errors/{name}", indexes=[steps],
                         columns=rr.Scalars.columns(scalars=trace.accumulated_errors.astype(float)))
        rec.send_columns(f"library_size/{name}", indexes=[steps],
                         columns=rr.Scalars.columns(scalars=trace.library_size.astype(float)))
    rec.flush()


def sine_job(*, duration: float = 200.0, noise: float = 0.05, sigma2: float = 0.5, seed: int = 0,
             rrd: str | Path | None = None, echo: Printer = print) -> dict[str, Any]:
    """Paper IV's Case 3 (PSL vs first-order Markov), then fuzzy PSL recognizing three patterns.

    With ``rrd`` the accumulated-error and library-size curves go to a rerun recording.
    """
    from hpsl.psl import DiscretePSL, FuzzyPSL, bayesian_responsibilities, recognition_error, template
    from hpsl.psl.markov import MarkovPredictor
    from hpsl.psl.sequences import quantized_sine

    seq = quantized_sine(duration=duration)
    n = len(seq)
    echo(f"Case 3 (Paper IV): 0.1 Hz sine, {duration:g} s at 20 Hz, 20 levels -> {n} symbols")
    echo("online predict-then-learn, one pass:")
    rows, curves = [], {}
    for name, learner in (("PSL", DiscretePSL()), ("Markov-1", MarkovPredictor())):
        t0 = time.perf_counter()
        trace = curves[name] = learner.learn(seq)
        dt = time.perf_counter() - t0
        last = trace.errors[-(len(trace) // 4):]
        rows.append((name, int(trace.accumulated_errors[-1]), 1 - float(last.mean()), len(learner),
                     (n - 1) / dt))
    echo(f"  {'model':9s} {'errors':>7s} {'last-quarter acc':>17s} {'library':>8s} {'events/s':>10s}")
    for name, errs, acc, size, rate in rows:
        echo(f"  {name:9s} {errs:7d} {acc:17.3f} {size:8d} {rate:10.0f}")
    if rrd is not None:
        _plot_case3(Path(rrd), curves)
        echo(f"  curves written to {rrd} (open with: rerun {rrd})")

    echo("\nfuzzy PSL with three contexts, Bayesian recognition of a switching stream:")
    patterns = {"rising": [0, 1, 2, 3], "falling": [3, 2, 1, 0], "zigzag": [0, 2, 1, 3]}
    rng = np.random.default_rng(seed)

    def stream(name: str, length: int) -> np.ndarray:
        p = patterns[name]
        clean = np.array([[p[i % 4]] for i in range(length)], dtype=float)
        return clean + rng.normal(0.0, noise, size=clean.shape)

    psl = FuzzyPSL(0.5, alpha_hat=0.8)
    for name in patterns:
        psl.learn(stream(name, 80), context=name)
    segments = ["rising", "zigzag", "falling", "rising"]
    events = np.vstack([stream(s, 60) for s in segments])
    labels = [s for s in segments for _ in range(60)]
    lam = bayesian_responsibilities(psl, events, sigma2=sigma2)
    dominant = np.array(psl.contexts)[lam.argmax(axis=1)]
    truth = template(labels, psl.contexts)
    err = recognition_error(lam, truth)
    echo(f"  library {len(psl)} hypotheses; contexts {', '.join(psl.contexts)}")
    for i, s in enumerate(segments):
        seg = dominant[i * 60:(i + 1) * 60]
        hit = np.flatnonzero(seg == s)
        when = f"recognized after {hit[0]} ticks" if hit.size else "not recognized"
        echo(f"  segment {i + 1} ({s:7s}): {when}, right on {np.mean(seg == s):.0%} of ticks")
    echo(f"  recognition error {err:.3f} (uniform guess: "
         f"{recognition_error(np.ones_like(lam), truth):.3f})")
    return {"errors": {r[0]: r[1] for r in rows}, "last_quarter": {r[0]: r[2] for r in rows},
            "recognition_error": err}
