"""Recognition of held-out apartment demonstrations under σ² and the context layer's prior.

The teacher demonstrates the four behaviors 10 times each in DART (seed 0) and, with
another seed (1000), ``--held`` more of each. For each (σ², stay) pair the controller
preset's stack learns the first set (the library does not depend on the pair) and
replays the held-out ones (no control) through a Bayesian context layer with Paper VII's
floor (``stay`` None) or a switching prior. Prints the recognition error (SPEC section 4) and the share of ticks
whose dominant context is the right one.

    python benchmarks/compare_context_priors.py [--held 3]
"""

from __future__ import annotations

import argparse
import itertools

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--held", type=int, default=3, help="held-out demonstrations per behavior (default 3)")
    args = ap.parse_args()

    from hpsl.experiments import apartment_stack
    from hpsl.layers import BayesianContextLayer, ContextParams
    from hpsl.psl import recognition_error, template
    from hpsl.stack import Replay
    from hpsl.teacher import Teacher, apartment_behaviors
    from hpsl.worlds.builtin import apartment
    from hpsl.worlds.dart import DartWorld

    behaviors = apartment_behaviors()
    teacher = Teacher(DartWorld(apartment(), seed=0), seed=0)
    demos = [d for b in behaviors.values() for d in teacher.demonstrations(b, n=10)]
    judge = Teacher(DartWorld(apartment(), seed=1000), seed=1000)
    held = {n: [judge.demonstrate(b) for _ in range(args.held)] for n, b in behaviors.items()}
    print(f"{'sigma2':>6s} {'stay':>6s} {'error':>6s} {'right':>6s}")
    for sigma2, stay in itertools.product((5.0, 1.0, 0.5, 0.2), (None, 0.999, 0.99)):
        # learning does not depend on the context layer: every pair learns the same library
        stack = apartment_stack(context=BayesianContextLayer(ContextParams(sigma2=sigma2, stay=stay))).train(demos)
        lam, truth, right = [], [], []
        for name, ds in held.items():
            for d in ds:
                res = stack.run(Replay(d.events, layout=d.layout, dt=1.0 / d.rate), len(d.events), seed=0)
                lam.append(res.responsibility["context"])
                truth.append(template([name] * len(d.events), res.contexts["context"]))
                right.append(np.mean([c == name for c in res.dominant("context")]))
        err = recognition_error(np.vstack(lam), np.vstack(truth))
        print(f"{sigma2:6g} {str(stay):>6s} {err:6.3f} {np.mean(right):6.3f}", flush=True)


if __name__ == "__main__":
    main()
