"""FuzzyPSL speed: learning rate and prediction latency on a realistic laser stream.

The stream: a Kompai-like robot (2 speeds + 20 laser beams, D = 22) in the pure-numpy
FakeWorld, driven by four reactive wandering behaviors (the four contexts). The library
is grown from that stream until it holds ``--target`` hypotheses (30,000 by default).
Then prediction is timed per step, for the trie-level matcher and for a naive baseline
that evaluates every condition of every hypothesis with numpy (padded body array), and
both must give the same predictions.

    python benchmarks/bench_fuzzy.py            # the issue's figures
    python benchmarks/bench_fuzzy.py --quick    # a small run (seconds)
"""

from __future__ import annotations

import argparse
import math
import platform
import time

import numpy as np

from hpsl.psl import FuzzyPSL
from hpsl.robots import KompaiLike
from hpsl.worlds import Box, FakeWorld, room

BEHAVIORS = {  # cruise speed, preferred turn, wall distance that triggers a turn
    "left-wall": (0.5, +0.6, 1.2),
    "right-wall": (0.5, -0.6, 1.2),
    "fast-wander": (0.7, +0.3, 0.8),
    "slow-wander": (0.3, -0.3, 1.6),
}


def furnished_room() -> object:
    base = room(8.0, 6.0)
    furniture = [Box("table", (5.5, 3.0), (1.6, 0.9, 0.8), kind="furniture"),
                 Box("sofa", (1.5, 5.2), (2.0, 0.8, 0.8), kind="furniture"),
                 Box("shelf", (7.4, 1.0), (0.5, 1.5, 1.8), kind="furniture")]
    return base.with_boxes(furniture)


def wander(world: FakeWorld, behavior: str, steps: int, rng: np.random.Generator) -> np.ndarray:
    """A reactive controller: cruise, turn away from near obstacles, quantised speeds."""
    cruise, turn, near = BEHAVIORS[behavior]
    event = world.reset(start=(rng.uniform(1.0, 2.5), rng.uniform(1.0, 2.0),
                               rng.uniform(-math.pi, math.pi)))
    out = [event]
    n = (event.size - 2)
    front = slice(n // 2 - 3, n // 2 + 3)
    for _ in range(steps - 1):
        ranges = event[2:]
        ahead = ranges[front].min()
        if ahead < near:
            v, w = 0.1, turn * 2.0
        else:
            left, right = ranges[n // 2:].mean(), ranges[: n // 2].mean()
            v, w = cruise, 0.4 * np.tanh(left - right) + 0.2 * turn
        v = round(v / 0.1) * 0.1 + rng.normal(0, 0.01)  # a teacher's quantised, noisy speeds
        w = round(w / 0.1) * 0.1 + rng.normal(0, 0.01)
        event = world.step(np.array([v, w]))
        out.append(event)
    return np.array(out)


def naive_match_set(psl: FuzzyPSL, padded: np.ndarray, lengths: np.ndarray,
                    hist_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Baseline: evaluate every condition of every hypothesis, then pick longest / best α."""
    n_hyp, lmax, _ = padded.shape
    depth = min(lmax, hist_s.shape[0])
    recent = hist_s[::-1][:depth]                              # condition i=1 is the newest
    d = np.abs(padded[:, :depth, :] - recent[None, :, :]).max(axis=2)
    member = np.maximum(1.0 - d, 0.0)
    member[np.arange(depth)[None, :] >= lengths[:, None]] = 1.0  # padding does not constrain
    alpha = member.min(axis=1)
    alpha[lengths > depth] = 0.0
    if not alpha.any():
        return np.zeros(0, np.int64), np.zeros(0)
    longest = lengths[alpha > 0].max()
    cand = np.flatnonzero((alpha > 0) & (lengths == longest))
    best = alpha[cand].max()
    ids = cand[alpha[cand] == best]
    return ids, alpha[ids]


def padded_bodies(psl: FuzzyPSL) -> tuple[np.ndarray, np.ndarray]:
    """(N, Lmax, D) scaled condition centers, newest condition first, and the lengths."""
    n, lmax = len(psl), psl.max_length
    padded = np.zeros((n, lmax, psl.dim))
    lengths = np.zeros(n, np.int64)
    for i, h in enumerate(psl.hypotheses):
        body = h.body[::-1] * psl._inv_eps
        padded[i, : len(body)] = body
        lengths[i] = len(body)
    return padded, lengths


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--target", type=int, default=30_000, help="library size to grow to")
    ap.add_argument("--episode", type=int, default=1_200, help="events per demonstration")
    ap.add_argument("--eps-range", type=float, default=0.25, help="cone width of the laser beams (m)")
    ap.add_argument("--queries", type=int, default=400, help="prediction steps timed")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quick", action="store_true", help="small library, few queries")
    args = ap.parse_args()
    if args.quick:
        args.target, args.queries = 2_000, 100

    rng = np.random.default_rng(args.seed)
    robot = KompaiLike()
    world = FakeWorld(furnished_room(), robot, seed=args.seed)
    eps = np.array([0.1, 0.1] + [args.eps_range] * robot.n_beams)
    psl = FuzzyPSL(eps, alpha_hat=0.9)
    names = list(BEHAVIORS)
    print(f"machine: {platform.processor() or platform.machine()}, python {platform.python_version()}, "
          f"numpy {np.__version__}")
    print(f"growing a library to {args.target} hypotheses (D = {eps.size}, {len(names)} contexts)")
    learn_time, learned, demo = 0.0, 0, 0
    while len(psl) < args.target:
        behavior = names[demo % len(names)]
        events = wander(world, behavior, args.episode, rng)
        t0 = time.perf_counter()
        psl.learn(events, context=behavior)
        dt = time.perf_counter() - t0
        learn_time += dt
        learned += len(events) - 1
        demo += 1
        print(f"  demo {demo:3d} {behavior:12s} library {len(psl):6d}  "
              f"{(len(events) - 1) / dt:7.0f} events/s", flush=True)
    print(f"learning: {learned} events in {learn_time:.1f} s = {learned / learn_time:.0f} events/s "
          f"(mean over the growth to {len(psl)} hypotheses, max length {psl.max_length})")

    test = wander(world, "left-wall", args.queries + psl.max_length + 1, rng)
    window = psl.max_length
    lam = {n: 1.0 for n in psl.contexts}
    padded, lengths = padded_bodies(psl)
    fast, naive, per_ctx, agree = [], [], [], 0
    for t in range(window, window + args.queries):
        hist = test[t - window: t]
        t0 = time.perf_counter()
        p = psl.predict(hist, lam)
        fast.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        psl.predict_with_contexts(hist, lam)
        per_ctx.append(time.perf_counter() - t0)
        hist_s = hist * psl._inv_eps
        t0 = time.perf_counter()
        ids, alpha = naive_match_set(psl, padded, lengths, hist_s)
        ref = psl._prediction(ids, psl._weights(ids, alpha, psl._lambda(lam)[:, None])[:, 0], None) \
            if ids.size else None
        naive.append(time.perf_counter() - t0)
        same = (p.event is None and (ref is None or ref.event is None)) or \
            (ref is not None and p.event is not None and np.array_equal(p.event, ref.event))
        agree += bool(same)
    fast_ms, naive_ms, ctx_ms = (1e3 * np.median(x) for x in (fast, naive, per_ctx))
    print(f"predict (trie levels):          median {fast_ms:.3f} ms/step")
    print(f"predict_with_contexts (+4 ctx): median {ctx_ms:.3f} ms/step")
    print(f"predict (naive, all conditions): median {naive_ms:.3f} ms/step")
    print(f"speed-up vs naive: {naive_ms / fast_ms:.1f}x; identical predictions {agree}/{args.queries}")


if __name__ == "__main__":
    main()
