"""ToTV from the target-reaching experiment's unseen starts, under variants of the stack.

Measures what each of this work's changes does to reaching and stopping at the TV: the
current ``apartment_stack()``; Paper VII's literal match set (``strategy="paper7"``); no
start marker; the run history at every tick (``change_history=False``); the ToTV
demonstrations of before (ending with an in-place turn to face the TV, no final stop);
and all of the old settings together. DART, the same 10 starts as
``hpsl experiment target-reaching`` (seed 0), ``--runs`` seeds each, 900 ticks.

    python benchmarks/compare_variants.py [--runs 3] [--variants current,oldall]
"""

from __future__ import annotations

import argparse
import math
import time
import zlib
from pathlib import Path

import numpy as np

VARIANTS = ("current", "paper7", "nomarker", "tickhist", "oldteacher", "oldall")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3, help="runs (seeds) per start (default 3)")
    ap.add_argument("--variants", default=",".join(VARIANTS), help=f"comma-separated, of {VARIANTS}")
    ap.add_argument("--out", default="hpsl-out/compare-variants", help="folder for the trained stacks")
    args = ap.parse_args()
    variants = args.variants.split(",")
    unknown = sorted(set(variants) - set(VARIANTS))
    if unknown:
        ap.error(f"unknown variants {unknown}; choose from {VARIANTS}")

    from hpsl.experiments import apartment_stack
    from hpsl.experiments.target_reaching import EXCLUDE, _seed, start_areas
    from hpsl.experiments.trials import Goal, Trial, demonstrate, draw_starts, run_trials
    from hpsl.teacher import Behavior, GoTo, apartment_behaviors
    from hpsl.worlds.builtin import apartment

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    description = apartment()
    world = description.to_json()
    starts = draw_starts(description, start_areas(), 10, _seed(0, 1, zlib.crc32(b"unseen")),
                         radius=0.3, height=1.2, exclude=EXCLUDE)
    now = demonstrate({"ToTV": apartment_behaviors()["ToTV"]}, 10, seed=0, sim="dart", world=world)
    before = Behavior("ToTV", [GoTo("1", "ToTV", heading=math.pi / 2)], starts=("2", "4", "5", "6"))
    old = demonstrate({"ToTV": before}, 10, seed=0, sim="dart", world=world)
    settings = {"current": ({}, now), "paper7": ({"strategy": "paper7"}, now),
                "nomarker": ({"start_marker": False}, now), "tickhist": ({"change_history": False}, now),
                "oldteacher": ({}, old),
                "oldall": ({"strategy": "paper7", "start_marker": False, "change_history": False}, old)}
    trials = []
    for v in variants:
        overrides, demos = settings[v]
        path = out / f"{v}.npz"
        apartment_stack(**overrides).train(demos).save(path)
        trials += [Trial(str(path), world, starts[s], seed=_seed(0, 2, s, j), ticks=900, goal=Goal("1"),
                         sim="dart", case=v)
                   for s in range(10) for j in range(args.runs)]
    t0 = time.perf_counter()
    records = run_trials(trials, progress=print, every=max(1, len(trials) // 10))
    print(f"{'variant':>11s} {'reached':>8s} {'stopped':>8s} {'coverage':>9s}")
    for v in variants:
        rs = [r for r in records if r["case"] == v]
        print(f"{v:>11s} {sum(r['goal_reached'] for r in rs):>4d}/{len(rs):<3d} "
              f"{sum(r['stopped_at_goal'] for r in rs):>8d} {np.mean([r['coverage'] for r in rs]):9.2f}")
    print(f"{len(trials)} trials in {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
