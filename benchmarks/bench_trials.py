"""Wall time of N closed-loop trials with 1 worker and with W workers, and the ratio.

The stack is trained once (the teacher's ToTV demonstrations, all four apartment
behaviors with ``--behaviors all``), saved, and the same N trials (starts drawn in
area 6, seeds 0..N-1, ``--ticks`` each) run first in this process (``workers=1``:
no pool) and then over a spawn-context process pool of W workers, in the same run. The
records are compared: they must be identical. The pool's time includes starting its
workers (each imports dartpy and loads the stack once).

Usage::

    python benchmarks/bench_trials.py [--trials 16] [--workers 2] [--ticks 600] [--sim dart]
                                      [--engine process|ray] [--behaviors ToTV|all]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=16)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--ticks", type=int, default=600)
    ap.add_argument("--sim", choices=("dart", "fake"), default="dart")
    ap.add_argument("--engine", choices=("process", "ray"), default="process")
    ap.add_argument("--behaviors", choices=("ToTV", "all"), default="ToTV")
    args = ap.parse_args()

    from hpsl.experiments import apartment_stack
    from hpsl.experiments.trials import Goal, Trial, demonstrate, draw_starts, run_trials
    from hpsl.teacher import apartment_behaviors
    from hpsl.worlds.builtin import apartment

    description = apartment()
    behaviors = apartment_behaviors()
    if args.behaviors == "ToTV":
        behaviors = {"ToTV": behaviors["ToTV"]}
    load = os.getloadavg()[0]
    print(f"bench_trials: {args.trials} trials x {args.ticks} ticks ({args.sim}), stack trained on "
          f"{', '.join(behaviors)}; {platform.machine()}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()}; load average {load:.2f} at the start"
          + (" (not idle: other processes share the cores, the ratio understates)" if load > 0.5 else ""))
    t0 = time.perf_counter()
    demos = demonstrate(behaviors, 10, seed=0, sim=args.sim, workers=1, progress=None)
    stack = apartment_stack().train(demos)
    print(f"  demonstrations and training: {time.perf_counter() - t0:.1f} s "
          f"(library {len(stack.state('observation').backend)})")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "stack.npz"
        stack.save(path)
        starts = draw_starts(description, "6", args.trials, seed=1, heading=0.0, jitter=0.2)
        trials = [Trial(str(path), description.to_json(), s, seed=k, ticks=args.ticks, goal=Goal("1"),
                        sim=args.sim) for k, s in enumerate(starts)]
        t0 = time.perf_counter()
        one = run_trials(trials, workers=1, progress=None)
        t_one = time.perf_counter() - t0
        c0 = os.times()
        t0 = time.perf_counter()
        many = run_trials(trials, workers=args.workers, engine=args.engine, progress=None)
        t_many = time.perf_counter() - t0
        c1 = os.times()
    # CPU seconds the pool's (joined) worker processes got, per wall second: the cores it
    # really had; below the worker count, other processes took the rest
    cores = (c1.children_user + c1.children_system - c0.children_user - c0.children_system) / t_many
    same = json.dumps(one) == json.dumps(many)
    per = t_one / args.trials
    print(f"  1 worker (in process): {t_one:7.2f} s  ({per:.3f} s per trial, "
          f"{args.trials * args.ticks / t_one:.0f} ticks/s)")
    print(f"  {args.workers} workers ({args.engine}):   {t_many:7.2f} s  (the workers got "
          f"{cores:.2f} cores on average{', Ray workers are not counted' if args.engine == 'ray' else ''})")
    print(f"  speed-up {t_one / t_many:.2f}x with {args.workers} workers; records identical: {same}")
    reached = sum(r["goal_reached"] for r in one)
    print(f"  ({reached}/{args.trials} trials reached the TV)")
    if not same:
        raise SystemExit("the records differ between worker counts")


if __name__ == "__main__":
    main()
