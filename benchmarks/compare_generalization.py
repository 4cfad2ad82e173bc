"""Library size and closed-loop success of the controller preset under options that generalize.

The question (issue 10): the main job's library grows by about one hypothesis per
training event. One cause: the match floor is also applied to *head* memberships, so
with ``b = 0.65`` and ``α̂ = 0.9`` a head "fits" only at a raw membership of 0.965
(``FuzzyPSL(head_floor=0)`` takes the raw membership instead). Another way to a smaller
library is to condense it after training (``condensed``: ``ObservationParams(condense=0.8)``,
:meth:`hpsl.psl.FuzzyPSL.condensed`). This script trains the
stack of each variant and measures, on the same DART demonstrations, starts and seeds:

- **library size** of the main job's library (the four apartment behaviors, 10
  demonstrations each, separate contexts) and hypotheses per training event (events
  after the on-change timing, start markers included);
- **target reaching**: ToTV learned from its 10 demonstrations alone, driven from the
  ``target-reaching`` experiment's 10 unseen starts (seed 0), ``--runs`` seeds each;
- **Paper VII cases 8-10**: all four behaviors as separate contexts, recognized online,
  from the ``control-recognition`` experiment's drawn starts (seed 0), the first
  ``--case-runs`` of each case's 20.

    nice python benchmarks/compare_generalization.py [--runs 2] [--case-runs 10] [--seed 0]
        [--variants current,headraw,headraw-a0.8,condensed]
"""

from __future__ import annotations

import argparse
import time
import zlib
from collections import Counter
from pathlib import Path

import numpy as np

VARIANTS = {
    "current": {},
    "headraw": {"head_floor": 0.0},
    "headraw-a0.85": {"head_floor": 0.0, "alpha_hat": 0.85},
    "headraw-a0.8": {"head_floor": 0.0, "alpha_hat": 0.8},
    "condensed": {"condense": 0.8},
    "condensed-0.75": {"condense": 0.75},
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=2, help="target reaching: seeds per start (default 2: 20 runs)")
    ap.add_argument("--case-runs", type=int, default=10, help="runs of each of cases 8-10 (default 10, of 20)")
    ap.add_argument("--variants", default="current,headraw,headraw-a0.8",
                    help=f"comma-separated, of {tuple(VARIANTS)}")
    ap.add_argument("--seed", type=int, default=0,
                    help="seed of the demonstrations, starts and trials (0: the experiments' own)")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--out", default="hpsl-out/compare-generalization", help="folder for the trained stacks")
    args = ap.parse_args()
    variants = args.variants.split(",")
    unknown = sorted(set(variants) - set(VARIANTS))
    if unknown:
        ap.error(f"unknown variants {unknown}; choose from {tuple(VARIANTS)}")

    from hpsl.demos import events_on_change
    from hpsl.experiments import apartment_stack
    from hpsl.experiments import control_recognition as cr
    from hpsl.experiments.target_reaching import EXCLUDE, _seed, start_areas
    from hpsl.experiments.trials import Goal, Trial, demonstrate, draw_starts, run_trials
    from hpsl.robots import KompaiLike
    from hpsl.teacher import apartment_behaviors
    from hpsl.worlds.builtin import apartment

    t_start = time.perf_counter()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    description = apartment()
    world = description.to_json()
    robot = KompaiLike()
    behaviors = apartment_behaviors()
    # the experiments' demonstrations: target-reaching's ToTV set, control-recognition's four
    totv = demonstrate({"ToTV": behaviors["ToTV"]}, 10, seed=args.seed, sim="dart", world=world,
                       workers=args.workers, progress=None)
    four = demonstrate({b: behaviors[b] for b in cr.BEHAVIORS}, 10, seed=args.seed, sim="dart", world=world,
                       workers=args.workers, progress=None)
    print(f"demonstrations: {len(totv)} ToTV, {len(four)} of four behaviors "
          f"({time.perf_counter() - t_start:.0f} s)", flush=True)
    # events learned by the main job's library: on-change events plus one start marker each
    n_events = sum(len(events_on_change(d, keep_last=True).events) + 1 for d in four)

    tr_starts = draw_starts(description, start_areas(), 10, _seed(args.seed, 1, zlib.crc32(b"unseen")),
                            radius=robot.radius, height=robot.height, exclude=EXCLUDE)
    case_list = [c for c in cr.PAPER_CASES if c.name in ("8", "9", "10")]
    case_starts = {}
    for case in case_list:
        nominal = float(description.resolve_start(case.start)[2])
        case_starts[case.start] = draw_starts(description, case.start, 20,
                                              cr._seed(args.seed, 1, zlib.crc32(case.start.encode())),
                                              heading=nominal, jitter=0.2, radius=robot.radius,
                                              height=robot.height)
    case_index = {c.name: i for i, c in enumerate(cr.cases())}
    ticks = {"TV": 1200, "kitchen": 1200, "lap": 2000}

    sizes, trials = {}, []
    for v in variants:
        overrides = VARIANTS[v]
        t_train = time.process_time()
        main_stack = apartment_stack(seed=args.seed, **overrides).train(four)
        t_train = time.process_time() - t_train
        psl = main_stack.state("observation").backend.psl
        sizes[v] = (len(psl), [lv.ids.n for lv in psl._levels])
        stops = int(np.sum(np.all(np.array([h.head for h in psl.hypotheses])[:, :four[0].layout.n_action] == 0.0,
                                  axis=1)))
        main_path = out / f"{v}-all.npz"
        main_stack.save(main_path)
        totv_path = out / f"{v}-totv.npz"
        apartment_stack(seed=args.seed, **overrides).train(totv).save(totv_path)
        trials += [Trial(str(totv_path), world, tr_starts[s], seed=_seed(args.seed, 2, s, j), ticks=900,
                         goal=Goal("1"), sim="dart", case=f"{v}|target")
                   for s in range(10) for j in range(args.runs)]
        for case in case_list:
            ci = case_index[case.name]
            trials += [Trial(str(main_path), world, case_starts[case.start][j], seed=cr._seed(args.seed, 2, ci, j),
                             ticks=ticks[case.goal], goal=cr.GOALS[case.goal], sim="dart",
                             case=f"{v}|{case.name}")
                       for j in range(args.case_runs)]
        print(f"  {v:14s} {overrides}: main library {sizes[v][0]} hypotheses = "
              f"{sizes[v][0] / n_events:.3f} per training event ({n_events} events), levels {sizes[v][1]}, "
              f"{stops} standing still (all actions 0), trained in {t_train:.1f} s CPU", flush=True)
    t0 = time.perf_counter()
    records = run_trials(trials, workers=args.workers, progress=print, every=max(1, len(trials) // 10))
    print(f"{len(trials)} DART trials in {time.perf_counter() - t0:.0f} s")
    print(f"{'variant':>14s} {'hyp/event':>9s} {'target: reached':>16s} {'stopped':>8s} "
          f"{'cases 8-10: goal':>17s} {'stopped':>8s} {'bumps/run':>9s}")
    for v in variants:
        tr = [r for r in records if r["case"] == f"{v}|target"]
        cs = [r for r in records if r["case"].startswith(f"{v}|") and not r["case"].endswith("|target")]
        bumps = np.mean([r["bumps"] for r in tr + cs])
        print(f"{v:>14s} {sizes[v][0] / n_events:9.3f} {sum(r['goal_reached'] for r in tr):>10d}/{len(tr):<5d} "
              f"{sum(r['stopped_at_goal'] for r in tr):>8d} {sum(r['goal_reached'] for r in cs):>11d}/{len(cs):<5d} "
              f"{sum(r['stopped_at_goal'] for r in cs):>8d} {bumps:9.2f}")
        for case in case_list:
            rs = [r for r in cs if r["case"] == f"{v}|{case.name}"]
            print(f"{'':>14s}   case {case.name}: outcome " + ", ".join(
                f"{k} {n}" for k, n in sorted(Counter(cr.outcome(r) for r in rs).items()))
                + f"; goal {sum(r['goal_reached'] for r in rs)}/{len(rs)}")
    print(f"total {time.perf_counter() - t_start:.0f} s")


if __name__ == "__main__":
    main()
