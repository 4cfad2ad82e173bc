"""Choose the apartment context layer's σ² on the training demonstrations alone, then test it.

The teacher demonstrates the four behaviors 10 times each in DART (seed 0), as the
``hpsl`` job does. Two-fold cross-validation on those 40 alone: the controller
preset's stack learns the odd-numbered demonstrations of every behavior and replays
the even ones, then the other way round; each replay records the observation
layer's per-context matches once (they do not depend on the context layer), and the
switching-prior update (``ContextParams(stay=...)``) is replayed on them for every
σ². The σ² with the lowest cross-validated recognition error is the choice. Only
then are the held-out demonstrations of another teacher seed (1000; the first of
each behavior is what ``hpsl`` recognizes) replayed through the stack trained on all
40, for every σ², so the choice can be checked against the figure it was not chosen on.

``stay`` is not chosen here: every replay is one behavior from start to end, so the
cross-validation would always prefer never to switch (stay -> 1).

    python benchmarks/cv_context_sigma.py [--held 4] [--stay 0.999]
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np

SIGMAS = (5.0, 2.0, 1.0, 0.5, 0.2)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--held", type=int, default=4, help="held-out demonstrations per behavior (default 4)")
    ap.add_argument("--stay", type=float, default=0.999, help="the switching prior (default 0.999)")
    args = ap.parse_args(argv)

    from _apartment_demos import training_and_held_out
    from hpsl.experiments import apartment_stack
    from hpsl.layers import BayesianContextLayer, ContextParams
    from hpsl.psl import recognition_error, switching_responsibilities, template
    from hpsl.stack import Replay

    print(f"Python {platform.python_version()} on {platform.machine()}; stay {args.stay}")
    t0 = time.perf_counter()
    by, held = training_and_held_out(args.held)
    print(f"demonstrations: {time.perf_counter() - t0:.1f} s")

    recorded: list = []

    class Recording(BayesianContextLayer):
        """The Bayesian layer, keeping a copy of every match it reads."""

        def step(self, state, tick, inputs):
            msg = inputs[self.below.name]
            recorded.append(None if msg is None else np.asarray(msg.match, dtype=float))
            return super().step(state, tick, inputs)

    def matches(stack, demos):
        out = []
        for d in demos:
            recorded.clear()
            res = stack.run(Replay(d.events, layout=d.layout, dt=1.0 / d.rate), len(d.events), seed=0)
            out.append((d.label, list(recorded), res.contexts["context"]))
        return out

    def error(replays, sigma2):
        lams, truths = [], []
        for label, ms, contexts in replays:
            lam = np.full(len(contexts), 1.0 / len(contexts))
            rows = []
            for m in ms:
                if m is not None:
                    like = np.exp(-(1.0 - np.clip(m, 0.0, 1.0)) ** 2 / (2.0 * sigma2))
                    lam = switching_responsibilities(like[None], stay=args.stay, prior=lam)[0]
                rows.append(lam)
            lams.append(np.array(rows))
            truths.append(template([label] * len(rows), contexts))
        return recognition_error(np.vstack(lams), np.vstack(truths))

    folds = []
    for fold in range(2):
        train = [d for ds in by.values() for i, d in enumerate(ds) if i % 2 != fold]
        test = [d for ds in by.values() for i, d in enumerate(ds) if i % 2 == fold]
        stack = apartment_stack(context=Recording(ContextParams(stay=args.stay))).train(train)
        folds += matches(stack, test)
        print(f"fold {fold}: {time.perf_counter() - t0:.1f} s", flush=True)
    cv = {s: error(folds, s) for s in SIGMAS}
    choice = min(cv, key=cv.get)
    stack = apartment_stack(context=Recording(ContextParams(stay=args.stay))).train(
        [d for ds in by.values() for d in ds])
    replays = matches(stack, held)
    job = replays[:len(by)]
    print(f"held-out replays: {time.perf_counter() - t0:.1f} s\n")
    print(f"{'sigma2':>6s} {'cv (training demos)':>20s} {'hpsl job (held-out)':>20s} "
          f"{f'all {len(held)} held-out':>16s}")
    for s in SIGMAS:
        mark = "  <- chosen by cv" if s == choice else ""
        print(f"{s:6g} {cv[s]:20.4f} {error(job, s):20.4f} {error(replays, s):16.4f}{mark}")
    print(f"\ntotal {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
