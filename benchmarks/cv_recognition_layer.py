"""Choose the apartment recognition layer's settings on the training demonstrations alone, then test them.

The recognition layer (:class:`hpsl.layers.RecognitionLayer`) reports which behavior
is going on from the observation layer's per-context matches and steers nothing, so
its settings can be sharper than the context layer's, whose ``λ`` drives the robot
(``σ² = 5``). Candidates: the switching filter (``stay`` 0.999) or explicit durations
(``durations=True``, log-normal lengths fitted to the demonstrations, ``spread`` 0.1 or
0.3, hazard ceiling 0.05), each at ``σ²`` 5, 2, 1, 0.5, 0.2, 0.1 and 0.05.

As ``benchmarks/cv_context_sigma.py`` does: the teacher demonstrates the four
behaviors 10 times each in DART (seed 0); two-fold cross-validation on those 40 alone
(the stack learns the odd-numbered demonstrations of every behavior and replays the
even ones, then the other way round; the matches are recorded once, they do not depend
on the context layers, and each candidate layer, trained on the fold's demonstrations,
is stepped over them). The candidate with the lowest cross-validated recognition error
is the choice. Only then are the held-out demonstrations of another teacher seed
(1000; the first of each behavior is what ``hpsl`` recognizes) and the manual tour of
``hpsl experiment control-recognition`` (seed 0) replayed through the stack trained on
all 40, for every candidate. ``settle``: ticks until the dominant context is the right
one for good (20 ticks = 1 s); the tour's ``lags``: ticks from the start of each leg of a
demonstrated behavior until the dominant context first names it.

Every replay is one behavior from start to end, so the cross-validation favours
holding over switching (it cannot choose ``stay``; it may favour durations for the same
reason): the tour is the check on switching.

Before the table it prints the evidence on the tour: per leg, the mean per-context
match and the share of ticks at which no context matches at all (``--tour-only``: only
that, without the cross-validation).

    python benchmarks/cv_recognition_layer.py [--held 4] [--tour-only]
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np

SIGMAS = (5.0, 2.0, 1.0, 0.5, 0.2, 0.1, 0.05)
FILTERS = (("stay 0.999", {"stay": 0.999}),
           ("durations, spread 0.1", {"durations": True, "spread": 0.1}),
           ("durations, spread 0.3", {"durations": True, "spread": 0.3}))


class Matches:
    """A sink keeping every per-context match the observation layer publishes."""

    def __init__(self, topic: str = "observation/match"):
        self.topic, self.rows = topic, []

    def on_message(self, topic, message) -> None:
        if topic.name == self.topic:
            self.rows.append(message)

    def close(self) -> None:
        pass


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--held", type=int, default=4, help="held-out demonstrations per behavior (default 4)")
    ap.add_argument("--tour-only", action="store_true", help="only the evidence on the tour, no cross-validation")
    args = ap.parse_args(argv)

    from hpsl.experiments import apartment_stack
    from hpsl.experiments.control_recognition import _seed, tour_behavior
    from hpsl.layers import RecognitionLayer, SwitchingParams
    from hpsl.layers.messages import dominant_context
    from hpsl.psl import recognition_error, template
    from hpsl.stack import Replay, Stack
    from hpsl.teacher import Teacher, apartment_behaviors
    from hpsl.worlds.builtin import apartment
    from hpsl.worlds.dart import DartWorld

    print(f"Python {platform.python_version()} on {platform.machine()}")
    t0 = time.perf_counter()
    behaviors = apartment_behaviors()
    teacher = Teacher(DartWorld(apartment(), seed=0), seed=0)
    by = {n: teacher.demonstrations(b, n=10) for n, b in behaviors.items()}
    judge = Teacher(DartWorld(apartment(), seed=1000), seed=1000)
    held = [judge.demonstrate(b) for _ in range(args.held) for b in behaviors.values()]
    tour = Teacher(DartWorld(apartment(), seed=0), seed=0).demonstrate(tour_behavior(), start="7", seed=_seed(0, 3))
    print(f"demonstrations and the tour: {time.perf_counter() - t0:.1f} s")

    def control_stack(demos):
        layers, modules = apartment_stack()._given
        return Stack([layers[0], layers[1]], modules, seed=0).train(demos)

    def record(stack, demos):
        out = []
        for d in demos:
            sink = Matches()
            stack.run(Replay(d.events, layout=d.layout, dt=1.0 / d.rate), len(d.events), seed=0, sinks=[sink])
            by_tick = {m.tick: m for m in sink.rows}
            out.append((d, [by_tick.get(t) for t in range(len(d.events))]))
        return out

    def responsibilities(settings, sigma2, train, replay):
        layer = RecognitionLayer(SwitchingParams(sigma2=sigma2, **settings))
        state = layer.new_state(0)
        layer.train(state, train)
        state.reset()
        lam = []
        for t, m in enumerate(replay):
            out = layer.step(state, t, {layer.match_topic: m})
            lam.append(out[layer.up_topic.name].lam)
        return np.array(lam), list(state.contexts)

    def score(settings, sigma2, train, replays, labels=None):
        lams, truths, settle = [], [], []
        for k, (d, ms) in enumerate(replays):
            lam, contexts = responsibilities(settings, sigma2, train, ms)
            truth = labels[k] if labels is not None else [d.label] * len(lam)
            judged = np.array([x in contexts for x in truth])
            lams.append(lam[judged])
            truths.append(template([x for x in truth if x in contexts], contexts))
            dom = [dominant_context(contexts, row) for row in lam]
            wrong = [t for t in range(len(dom)) if judged[t] and dom[t] != truth[t]]
            settle.append(wrong[-1] + 1 if wrong else 0)
        return recognition_error(np.vstack(lams), np.vstack(truths)), settle, lam, contexts

    def tour_evidence(replay) -> None:
        d, ms = replay
        labels = list(d.step_labels)
        names = next(m.contexts for m in ms if m is not None)
        print("\n| tour leg | ticks | mean match (" + ", ".join(names) + ") | ticks with no match at all |")
        print("|---|---|---|---|")
        t = 0
        while t < len(labels):
            u = t
            while u < len(labels) and labels[u] == labels[t]:
                u += 1
            m = np.array([np.zeros(len(names)) if x is None else np.asarray(x.match) for x in ms[t:u]])
            first = m[:60]
            print(f"| {labels[t]} ({t / 20:.0f}-{u / 20:.0f} s) | {u - t} | "
                  + ", ".join(f"{v:.3f}" for v in m.mean(axis=0))
                  + f" | {np.mean(m.max(axis=1) == 0):.0%} (first 3 s: {np.mean(first.max(axis=1) == 0):.0%}) |")
            t = u
        print()

    if args.tour_only:
        every = [d for ds in by.values() for d in ds]
        (tour_replay,) = record(control_stack(every), [tour])
        tour_evidence(tour_replay)
        print(f"total {time.perf_counter() - t0:.0f} s")
        return
    folds = []
    for fold in range(2):
        train = [d for ds in by.values() for i, d in enumerate(ds) if i % 2 != fold]
        test = [d for ds in by.values() for i, d in enumerate(ds) if i % 2 == fold]
        folds.append((train, record(control_stack(train), test)))
        print(f"fold {fold}: {time.perf_counter() - t0:.1f} s", flush=True)
    candidates = [(name, s, sigma2) for name, s in FILTERS for sigma2 in SIGMAS]
    cv = {}
    for name, s, sigma2 in candidates:
        errs = [score(s, sigma2, train, reps)[0] * len(reps) for train, reps in folds]
        cv[(name, sigma2)] = sum(errs) / sum(len(reps) for _, reps in folds)
    choice = min(cv, key=cv.get)
    every = [d for ds in by.values() for d in ds]
    stack = control_stack(every)
    replays = record(stack, held)
    job = replays[:len(behaviors)]
    (tour_replay,) = record(stack, [tour])
    print(f"held-out replays and the tour: {time.perf_counter() - t0:.1f} s")
    tour_evidence(tour_replay)
    print(f"| filter | σ² | cv (training demos) | hpsl job's {len(job)} held-out (settle, ticks) | "
          f"{len(replays)} held-out (settled within 1 s) | tour | tour lags (ticks) |")
    print("|---|---|---|---|---|---|---|")
    legs = []
    for t, lab in enumerate(tour.step_labels):
        if t == 0 or lab != tour.step_labels[t - 1]:
            legs.append((lab, t))
    for name, s, sigma2 in candidates:
        e4, st4, _, _ = score(s, sigma2, every, job)
        e16, st16, _, _ = score(s, sigma2, every, replays)
        et, _, lam, contexts = score(s, sigma2, every, [tour_replay], labels=[list(tour.step_labels)])
        dom = [dominant_context(contexts, row) for row in lam]
        lags = []
        for i, (lab, first) in enumerate(legs):
            if lab not in contexts or first == 0:
                continue
            end = legs[i + 1][1] if i + 1 < len(legs) else len(dom)
            hit = next((t - first for t in range(first, end) if dom[t] == lab), end - first)
            lags.append(f"{lab} {hit}")
        mark = " **(chosen by cv)**" if (name, sigma2) == choice else ""
        print(f"| {name}{mark} | {sigma2:g} | {cv[(name, sigma2)]:.4f} | {e4:.4f} ({', '.join(map(str, st4))}) | "
              f"{e16:.4f} ({sum(x <= 20 for x in st16)}/{len(st16)}, max {max(st16)}) | {et:.4f} | {', '.join(lags)} |")
    print(f"\ncontrol's context layer for comparison: the stay 0.999 rows at σ² = 5 are apartment_stack()'s "
          f"context layer\ntotal {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
