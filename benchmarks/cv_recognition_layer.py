"""Choose the apartment recognition layer's settings on the training demonstrations alone, then test them.

The recognition layer (:class:`hpsl.layers.RecognitionLayer`) reports which behavior
is going on from the observation layer's per-context matches and steers nothing, so
its settings can be sharper than the context layer's, whose ``λ`` drives the robot
(``σ² = 5``). Candidates: the switching filter (``stay`` 0.999) or explicit durations
(``durations=True``, log-normal lengths fitted to the demonstrations, ``spread`` 0.1,
hazard ceiling 0.05), each at ``σ²`` 5, 2, 1, 0.5, 0.2 and 0.1, each without
nearest-event evidence or with it (``nearest="fallback"``: on the ticks at which no
context matches, each context's nearest demonstrated event weighs it, at
``nearest_sigma2`` 0.02, 0.01 or 0.005; ``nearest="always"``: on every tick, at 0.05,
0.02 or 0.01; the nearest event sought in the whole event or in its observation alone,
``nearest_dims="observation"``).

As ``benchmarks/cv_context_sigma.py`` does: the teacher demonstrates the four
behaviors 10 times each in DART (seed 0); two-fold cross-validation on those 40 alone
(the stack learns the odd-numbered demonstrations of every behavior and replays the
even ones, then the other way round). Replayed are the fold's demonstrations one by
one and, so that switching is tested too, chains: for each ordered pair of behaviors
one demonstration of the first followed by one of the second, replayed as one stream
(12 per fold; the second starts where its demonstration started, not where the first
ended). The matches are recorded once (they do not depend on the recognition layer);
each candidate's ``λ`` is the filter of :mod:`hpsl.psl` the layer runs
(``switching_responsibilities`` / ``segment_responsibilities``) over the likelihoods
the layer computes from those matches and from the nearest demonstrated events of the
fold's training demonstrations (``SwitchingState.nearest_membership``); the script
checks that stepping the layer itself gives the same ``λ`` for the chosen candidate.
The choice is the lowest cross-validated recognition error over every tick of the
single replays and the chains together. Only then are the held-out demonstrations of
another teacher seed (1000; the first of each behavior is what ``hpsl`` recognizes) and
the manual tour of ``hpsl experiment control-recognition`` (seed 0) replayed through
the stack trained on all 40, for every candidate. ``settle``: ticks until the
dominant context is the right one for good (20 ticks = 1 s); the chains' and the
tour's ``lags``: ticks from the start of a demonstrated behavior until the dominant
context first names it.

Before the table it prints the evidence on the tour: per leg, the mean per-context
match, the share of ticks at which no context matches at all, and which behavior's
demonstrations the robot's true pose is nearest (position, and heading at 0.5 m per
radian: ``pose nearest``, the share of the leg's ticks per behavior) — where that is
not the leg's label, the tour drives another behavior's way (``--tour-only``: only
that, without the cross-validation). After the table: each tour leg's part of the
tour's recognition error for the default, the fallback at the default's σ² and the
choice.

    python benchmarks/cv_recognition_layer.py [--held 4] [--tour-only]
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np

SIGMAS = (5.0, 2.0, 1.0, 0.5, 0.2, 0.1)
FILTERS = (("stay 0.999", {"stay": 0.999}),
           ("durations, spread 0.1", {"durations": True, "spread": 0.1}))
NEAREST = (("off", None, "all"),) + tuple((mode, s, dims) for dims in ("all", "observation")
                                          for mode, values in (("fallback", (0.02, 0.01, 0.005)),
                                                               ("always", (0.05, 0.02, 0.01)))
                                          for s in values)


class Matches:
    """A sink keeping every per-context match the observation layer publishes."""

    def __init__(self, topic: str = "observation/match"):
        self.topic, self.rows = topic, []

    def on_message(self, topic, message) -> None:
        if topic.name == self.topic:
            self.rows.append(message)

    def close(self) -> None:
        pass


def candidate_params(settings: dict, sigma2: float, nearest: str, nearest_sigma2: float | None, dims: str = "all"):
    from hpsl.layers import SwitchingParams

    extra = {} if nearest == "off" else {"nearest": nearest, "nearest_sigma2": nearest_sigma2, "nearest_dims": dims}
    return SwitchingParams(sigma2=sigma2, **settings, **extra)


def likelihoods(params, match: np.ndarray, near: np.ndarray) -> np.ndarray:
    """What the layer weighs each tick with (``SwitchingContextLayer._likelihood``), for a whole replay."""
    like = np.exp(-(1.0 - np.clip(match, 0.0, 1.0)) ** 2 / (2.0 * params.sigma2))
    if params.nearest == "off":
        return like
    by_near = np.exp(-(1.0 - near) ** 2 / (2.0 * params.nearest_sigma2))
    if params.nearest == "always":
        return like * by_near
    none = ~np.any(match > 0, axis=1)
    like[none] = by_near[none]
    return like


def responsibilities(params, hazards: np.ndarray, match: np.ndarray, near: np.ndarray) -> np.ndarray:
    from hpsl.psl import segment_responsibilities, switching_responsibilities

    like = likelihoods(params, match, near)
    if params.durations:
        return segment_responsibilities(like, hazards)
    return switching_responsibilities(like, stay=params.stay)


def pose_nearest(poses: np.ndarray, by_behavior: dict[str, np.ndarray]) -> np.ndarray:
    """Per tick, the index of the behavior whose demonstrated poses lie nearest (m + 0.5 m/rad)."""
    out = np.empty((len(poses), len(by_behavior)))
    for k, ref in enumerate(by_behavior.values()):
        for lo in range(0, len(poses), 256):
            q = poses[lo:lo + 256]
            d = np.hypot(ref[None, :, 0] - q[:, None, 0], ref[None, :, 1] - q[:, None, 1])
            dh = np.abs((ref[None, :, 2] - q[:, None, 2] + np.pi) % (2 * np.pi) - np.pi)
            out[lo:lo + 256, k] = (d + 0.5 * dh).min(axis=1)
    return out.argmin(axis=1)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--held", type=int, default=4, help="held-out demonstrations per behavior (default 4)")
    ap.add_argument("--tour-only", action="store_true", help="only the evidence on the tour, no cross-validation")
    args = ap.parse_args(argv)

    from _apartment_demos import training_and_held_out
    from hpsl.experiments import apartment_stack
    from hpsl.experiments.control_recognition import _seed, tour_behavior
    from hpsl.layers import RecognitionLayer, SwitchingParams
    from hpsl.layers.messages import ContextMatch, RobotEvent, dominant_context
    from hpsl.psl import recognition_error, template
    from hpsl.stack import Replay, Stack
    from hpsl.teacher import Teacher
    from hpsl.worlds.builtin import apartment
    from hpsl.worlds.dart import DartWorld

    print(f"Python {platform.python_version()} on {platform.machine()}")
    t0 = time.perf_counter()
    by, held = training_and_held_out(args.held)
    tour = Teacher(DartWorld(apartment(), seed=0), seed=0).demonstrate(tour_behavior(), start="7", seed=_seed(0, 3))
    print(f"demonstrations and the tour: {time.perf_counter() - t0:.1f} s")

    def control_stack(demos):
        layers, modules = apartment_stack()._given
        return Stack([layers[0], layers[1]], modules, seed=0).train(demos)

    def record(stack, streams):
        """(events, labels per tick, matches (T, K)) per stream of (events, labels, layout, rate)."""
        out = []
        for events, labels, layout, rate in streams:
            sink = Matches()
            stack.run(Replay(events, layout=layout, dt=1.0 / rate), len(events), seed=0, sinks=[sink])
            by_tick = {m.tick: m for m in sink.rows}
            if any(by_tick[t].contexts != tuple(by) for t in by_tick):
                raise ValueError(f"the matches name other contexts than the behaviors {tuple(by)}")
            out.append((np.asarray(events), list(labels), np.array([by_tick[t].match for t in range(len(events))])))
        return out

    def single(d):
        return d.events, [d.label] * len(d.events), d.layout, d.rate

    def chain(a, b):
        return np.vstack([a.events, b.events]), [a.label] * len(a.events) + [b.label] * len(b.events), a.layout, a.rate

    def evidence_layer(train):
        """Recognition layer states trained on ``train`` with nearest-event evidence, by ``nearest_dims``:
        their hazards and nearest events."""
        states = {}
        for dims in ("all", "observation"):
            layer = RecognitionLayer(SwitchingParams(durations=True, spread=0.1, nearest="fallback", nearest_dims=dims))
            states[dims] = layer.new_state(0)
            layer.train(states[dims], train)
        return states

    names = list(by)
    every = [d for ds in by.values() for d in ds]
    poses = {n: np.vstack([d.poses for d in ds]) for n, ds in by.items()}

    def tour_evidence(replay) -> None:
        events, labels, ms = replay
        nearest_pose = pose_nearest(np.asarray(tour.poses), poses)
        print("\n| tour leg | ticks | mean match (" + ", ".join(names) + ") | ticks with no match at all | "
              "pose nearest (" + ", ".join(names) + ") |")
        print("|---|---|---|---|---|")
        t = 0
        while t < len(labels):
            u = t
            while u < len(labels) and labels[u] == labels[t]:
                u += 1
            m = ms[t:u]
            share = np.bincount(nearest_pose[t:u], minlength=len(names)) / (u - t)
            print(f"| {labels[t]} ({t / 20:.0f}-{u / 20:.0f} s) | {u - t} | "
                  + ", ".join(f"{v:.3f}" for v in m.mean(axis=0))
                  + f" | {np.mean(m.max(axis=1) == 0):.0%} (first 3 s: {np.mean(m[:60].max(axis=1) == 0):.0%}) | "
                  + ", ".join(f"{v:.0%}" for v in share) + " |")
            t = u
        print()

    tour_stream = (tour.events, tour.step_labels, tour.layout, tour.rate)
    if args.tour_only:
        (tour_replay,) = record(control_stack(every), [tour_stream])
        tour_evidence(tour_replay)
        print(f"total {time.perf_counter() - t0:.0f} s")
        return

    folds = []  # (recognition layer state trained on the fold, single replays, chains)
    for fold in range(2):
        train = [d for ds in by.values() for i, d in enumerate(ds) if i % 2 != fold]
        test = {n: [d for i, d in enumerate(ds) if i % 2 == fold] for n, ds in by.items()}
        pairs = [(a, b) for a in names for b in names if a != b]
        chains = [chain(test[a][k % len(test[a])], test[b][(k + 1) % len(test[b])]) for k, (a, b) in enumerate(pairs)]
        stack = control_stack(train)
        singles = record(stack, [single(d) for ds in test.values() for d in ds])
        folds.append((evidence_layer(train), singles, record(stack, chains)))
        print(f"fold {fold}: {time.perf_counter() - t0:.1f} s", flush=True)
    stack = control_stack(every)
    replays = record(stack, [single(d) for d in held])
    job = replays[:len(by)]
    (tour_replay,) = record(stack, [tour_stream])
    state_all = evidence_layer(every)
    print(f"held-out replays and the tour: {time.perf_counter() - t0:.1f} s")
    tour_evidence(tour_replay)

    near_cache: dict[tuple[int, str], np.ndarray] = {}

    def near_of(states, dims, events):
        key = (id(events), dims)
        if key not in near_cache:
            near_cache[key] = states[dims].nearest_membership(events)
        return near_cache[key]

    def score(params, states, reps):
        """Recognition error over the pooled ticks, ticks until settled per replay, lags at each switch, last λ."""
        lams, truths, settle, lags = [], [], [], []
        state = states["all"]
        contexts = list(state.contexts)
        for events, labels, ms in reps:
            near = None if params.nearest == "off" else near_of(states, params.nearest_dims, events)
            lam = responsibilities(params, state.hazards, ms, near)
            judged = np.array([x in contexts for x in labels])
            lams.append(lam[judged])
            truths.append(template([x for x in labels if x in contexts], contexts))
            dom = [dominant_context(contexts, row) for row in lam]
            wrong = [t for t in range(len(dom)) if judged[t] and dom[t] != labels[t]]
            settle.append(wrong[-1] + 1 if wrong else 0)
            for t in range(1, len(labels)):
                if labels[t] != labels[t - 1] and labels[t] in contexts:
                    end = next((u for u in range(t, len(labels)) if labels[u] != labels[t]), len(labels))
                    lags.append((labels[t], next((u - t for u in range(t, end) if dom[u] == labels[t]), end - t)))
        lam_all, truth_all = np.vstack(lams), np.vstack(truths)
        return recognition_error(lam_all, truth_all), len(lam_all), settle, lags, lam

    candidates = [(fname, s, sigma2, mode, ns2, dims) for fname, s in FILTERS for sigma2 in SIGMAS
                  for mode, ns2, dims in NEAREST]
    if tuple(state_all["all"].contexts) != tuple(by) or any(s.get("spread", 0.1) != 0.1 for _, s in FILTERS):
        raise ValueError("the hazards of evidence_layer() are those of spread 0.1 over the behaviors in order")
    cv = {}
    for cand in candidates:
        fname, s, sigma2, mode, ns2, dims = cand
        params = candidate_params(s, sigma2, mode, ns2, dims)
        tot, n, chain_lags = 0.0, 0, []
        for state, singles, chains in folds:
            for reps in (singles, chains):
                e, ticks, _, lags, _ = score(params, state, reps)
                tot, n = tot + e * ticks, n + ticks
                if reps is chains:
                    chain_lags += [lag for _, lag in lags]
        cv[cand[:1] + cand[2:]] = (tot / n, chain_lags)
    choice = min(cv, key=lambda k: cv[k][0])
    print(f"cross-validation of {len(candidates)} candidates: {time.perf_counter() - t0:.1f} s", flush=True)

    print(f"| filter | σ² | nearest (σ², dimensions) | cv (training demos and chains) | chain lags (median, within 1 s) | "
          f"hpsl job's {len(job)} held-out (settle, ticks) | {len(replays)} held-out (settled within 1 s) | "
          "tour | tour right | tour lags (ticks) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for cand in candidates:
        fname, s, sigma2, mode, ns2, dims = cand
        key = cand[:1] + cand[2:]
        params = candidate_params(s, sigma2, mode, ns2, dims)
        e4, _, st4, _, _ = score(params, state_all, job)
        e16, _, st16, _, _ = score(params, state_all, replays)
        et, _, _, tlags, lam = score(params, state_all, [tour_replay])
        labels = tour_replay[1]
        contexts = state_all["all"].contexts
        judged = [t for t, x in enumerate(labels) if x in contexts]
        dom = [dominant_context(contexts, row) for row in lam]
        right = np.mean([dom[t] == labels[t] for t in judged])
        mark = " **(chosen by cv)**" if key == choice else ""
        clags = cv[key][1]
        near = "off" if mode == "off" else f"{mode} ({ns2:g}, {dims})"
        print(f"| {fname}{mark} | {sigma2:g} | {near} | {cv[key][0]:.4f} | {np.median(clags):.1f}, "
              f"{sum(x <= 20 for x in clags)}/{len(clags)} | {e4:.4f} ({', '.join(map(str, st4))}) | "
              f"{e16:.4f} ({sum(x <= 20 for x in st16)}/{len(st16)}, max {max(st16)}) | {et:.4f} | {right:.1%} | "
              + ", ".join(f"{lab} {lag}" for lab, lag in tlags) + " |")

    # the chosen candidate, stepped through the layer itself, gives the same λ on the tour
    fname, sigma2, mode, ns2, dims = choice
    params = candidate_params(dict(FILTERS)[fname], sigma2, mode, ns2, dims)
    layer = RecognitionLayer(params)
    state = layer.new_state(0)
    layer.train(state, every)
    state.reset()
    events, labels, ms = tour_replay
    stepped = np.array([layer.step(state, t, {
        layer.match_topic: ContextMatch(tick=t, source="observation", contexts=tuple(state.contexts), match=ms[t]),
        layer.event_topic: RobotEvent(tick=t, source="robot", event=events[t], time=t / tour.rate)})[
        layer.up_topic.name].lam for t in range(len(events))])
    fast = score(params, state_all, [tour_replay])[4]
    np.testing.assert_allclose(stepped, fast, rtol=1e-9, atol=1e-12)
    print(f"\nchosen: {fname}, σ² {sigma2:g}, nearest {mode}" + ("; " if mode == "off" else f" ({ns2:g}, {dims}); ")
          + f"the layer stepped tick by tick gives the table's λ on the tour (max difference "
          f"{np.max(np.abs(stepped - fast)):.1e})")
    # where the tour's error comes from: each leg's part of it (they add up to the tour's error)
    labels = tour_replay[1]
    contexts = list(state_all["all"].contexts)
    judged = [t for t, x in enumerate(labels) if x in contexts]
    default = ("durations, spread 0.1", 0.2, "off", None, "all")
    shown = [(default, "the default")] + [(("durations, spread 0.1", 0.2, "fallback", 0.02, "all"), "fallback 0.02")] \
        + ([(choice, "the choice")] if choice != default else [])
    print("\n| tour leg | " + " | ".join(f"part of the error ({what})" for _, what in shown) + " |")
    print("|---|" + "---|" * len(shown))
    parts = []
    for key, _ in shown:
        fname, sigma2, mode, ns2, dims = key
        lam = score(candidate_params(dict(FILTERS)[fname], sigma2, mode, ns2, dims), state_all, [tour_replay])[4]
        parts.append(np.abs(lam - template([x if x in contexts else contexts[0] for x in labels], contexts)).sum(axis=1)
                     / (len(judged) * len(contexts)))
    t = 0
    while t < len(labels):
        u = next((v for v in range(t, len(labels)) if labels[v] != labels[t]), len(labels))
        if labels[t] in contexts:
            print(f"| {labels[t]} ({t / 20:.0f}-{u / 20:.0f} s) | " + " | ".join(f"{p[t:u].sum():.4f}" for p in parts) + " |")
        t = u
    print("| all | " + " | ".join(f"{p[judged].sum():.4f}" for p in parts) + " |")
    print(f"\ncontrol's context layer for comparison: the stay 0.999 row at σ² = 5 without nearest evidence is "
          f"apartment_stack()'s context layer\ntotal {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
