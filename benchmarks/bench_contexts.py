"""Cost of the per-context match sets (``strategy="contexts"``) against Paper VII's literal rule.

The teacher demonstrates the four apartment behaviors (fake world, 10 each); one
controller-preset library is trained per strategy (on-change events, start marker, as
``hpsl.experiments.apartment_stack`` does), then ``predict_with_contexts`` (what the
observation layer calls every tick) is timed over the events of held-out
demonstrations, for each library under both rules (the rule is a read-time choice), in
the same run. Prints ms per step and the ratio.

    python benchmarks/bench_contexts.py [--demos 10]
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--demos", type=int, default=10, help="demonstrations per behavior (default 10)")
    ap.add_argument("--steps", type=int, default=2000, help="predictions timed per case (default 2000)")
    args = ap.parse_args()

    from hpsl.experiments import apartment_stack
    from hpsl.teacher import Teacher, apartment_behaviors
    from hpsl.worlds import FakeWorld
    from hpsl.worlds.builtin import apartment

    behaviors = apartment_behaviors()
    teacher = Teacher(FakeWorld(apartment(), seed=0), seed=0)
    demos = [d for b in behaviors.values() for d in teacher.demonstrations(b, n=args.demos)]
    judge = Teacher(FakeWorld(apartment(), seed=1), seed=1)
    held = np.vstack([judge.demonstrate(b).events for b in behaviors.values()])[: args.steps + 1]
    print(f"{len(demos)} demonstrations; timing {len(held) - 1} predictions per case")
    libraries = {}
    for strategy in ("contexts", "paper7"):
        t0 = time.perf_counter()
        stack = apartment_stack(strategy=strategy).train(demos)
        libraries[strategy] = stack.state("observation").backend.psl
        print(f"  trained with {strategy:8s}: {len(libraries[strategy])} hypotheses "
              f"(longest {libraries[strategy].max_length}) in {time.perf_counter() - t0:.1f} s")
    print(f"{'library':>10s} {'rule':>9s} {'ms/step':>8s}")
    for trained, psl in libraries.items():
        times = {}
        keep = max(1, psl.max_length)
        for rule in ("paper7", "contexts"):
            psl.strategy = rule
            t0 = time.perf_counter()
            for t in range(1, len(held)):
                psl.predict_with_contexts(held[max(0, t - keep):t])
            times[rule] = (time.perf_counter() - t0) / (len(held) - 1) * 1e3
            print(f"{trained:>10s} {rule:>9s} {times[rule]:8.3f}")
        psl.strategy = trained
        print(f"{'':>10s} contexts / paper7 = {times['contexts'] / times['paper7']:.2f}x")


if __name__ == "__main__":
    main()
