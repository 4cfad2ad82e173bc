"""FuzzyPSL speed on a realistic laser stream: learning, prediction, against baselines in the same run.

The stream: a Kompai-like robot (2 speeds + 20 laser beams, D = 22) in the pure-numpy
FakeWorld, driven by four reactive wandering behaviors (the four contexts). For each
preset a library is grown from that stream through ``--small``, ``--target`` and
``--big`` hypotheses (1,000, 30,000 and 100,000 by default); at each size, in one run:

- **learning at that size**: events/s while learning ``--at-size`` more events (one
  demonstration per behavior) into the grown library; and the first ``--ref-demos``
  of those demonstrations learned into copies of the same library by the **numpy
  path** (compiled kernel off) and by the **reference path** (``FuzzyPSL._reference``:
  every step matched by the plain scan ``_reference_match``), against the fast path
  on the same events: events/s of each and the ratios, and whether the three
  libraries are identical, hypothesis for hypothesis (they must be).

At ``--target`` (both presets) and ``--big`` (the controller preset), also:

- **prediction** over a held-out stream, step after step as a run sees it
  (``predict`` and ``predict_with_contexts``), against
  - the **reference scan** (``FuzzyPSL._reference_match``: every condition of every
    hypothesis once, as ``(D, n)`` blocks, no index or bound; the same selection and
    defuzzification after it), which must give identical predictions, and
  - the **memory floor**: the time numpy needs to copy the library's condition
    centers once (``N x D`` float64, the bytes a full scan must read), measured
    interleaved with the prediction timings;
- **cold predictions**: the same queries in a shuffled order (no continuity from one
  query to the next: the root bound prunes little and most roots are scanned);
- with numba installed (the ``fast`` extra), the **numpy path** against the compiled
  kernel: ``predict`` on the same queries with the kernel switched off (results must
  be identical).

Each method is timed in its own pass over the same queries (median of each, passes
interleaved), so that no method runs on caches another one warmed.

Times are the process's CPU time by default (``--clock cpu``): on a machine shared with
other jobs, wall-clock time mostly measures how long the process waited for a core
(``--clock wall`` for wall-clock time).

    python benchmarks/bench_fuzzy.py                     # both presets at 1k, 30k and 100k
    python benchmarks/bench_fuzzy.py --preset controller --big 0
    python benchmarks/bench_fuzzy.py --quick             # a small run (seconds)
"""

from __future__ import annotations

import argparse
import copy
import math
import os
import platform
import time

import numpy as np

from hpsl.psl import FuzzyPSL
from hpsl.robots import KompaiLike
from hpsl.worlds import Box, FakeWorld, room

CLOCK = time.process_time  # set by --clock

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


def make_library(preset: str, eps: np.ndarray) -> FuzzyPSL:
    if preset == "controller":  # what hpsl.experiments.apartment_stack's observation layer builds
        return FuzzyPSL(eps, alpha_hat=0.9, conjunction="mean", match_floor=0.65, saturation=0.9,
                        strategy="contexts")
    return FuzzyPSL(eps, alpha_hat=0.9)  # the papers' defaults: min conjunction, Paper VII's rule


def grow(psl: FuzzyPSL, world: FakeWorld, rng: np.random.Generator, target: int, episode: int,
         demo: int) -> tuple[int, float, int]:
    """Learn wandering demonstrations until the library holds ``target`` hypotheses."""
    names = list(BEHAVIORS)
    learn_time, learned = 0.0, 0
    while len(psl) < target:
        events = wander(world, names[demo % len(names)], episode, rng)
        t0 = CLOCK()
        psl.learn(events, context=names[demo % len(names)])
        learn_time += CLOCK() - t0
        learned += len(events) - 1
        demo += 1
    return learned, learn_time, demo


def same(a, b) -> bool:
    if (a.event is None) != (b.event is None):
        return False
    return a.event is None or (np.array_equal(a.event, b.event) and a.trust == b.trust
                               and a.hypothesis == b.hypothesis)


def copy_floor(psl: FuzzyPSL, repeats: int = 30) -> float:
    """Median seconds numpy takes to copy all condition centers once (N x D float64)."""
    src = np.random.default_rng(0).normal(size=(psl.dim, len(psl)))
    dst = np.empty_like(src)
    times = []
    for _ in range(repeats):
        t0 = CLOCK()
        np.copyto(dst, src)
        times.append(CLOCK() - t0)
    return float(np.median(times))


def time_predictions(psl: FuzzyPSL, test: np.ndarray, queries: int, passes: int = 2) -> dict[str, float]:
    """Median ms per step of each method, each in its own pass (passes interleaved)."""
    window = psl.max_length
    lam = {n: 1.0 for n in psl.contexts}
    steps = list(range(window, window + queries))
    rng = np.random.default_rng(1)
    shuffled = list(rng.permutation(steps))
    from hpsl.psl import _kernels

    kernel = _kernels.root_scan() is not None
    times: dict[str, list[float]] = {k: [] for k in ("predict", "with_contexts", "reference", "cold", "floor",
                                                     "numpy")}
    agree = total = 0
    for _ in range(passes):
        times["floor"].append(copy_floor(psl))
        results = []
        for t in steps:
            t0 = CLOCK()
            results.append(psl.predict(test[t - window: t], lam))
            times["predict"].append(CLOCK() - t0)
        for t in steps:
            t0 = CLOCK()
            psl.predict_with_contexts(test[t - window: t], lam)
            times["with_contexts"].append(CLOCK() - t0)
        psl._reference = True
        try:
            for t, fast in zip(steps, results):
                t0 = CLOCK()
                ref = psl.predict(test[t - window: t], lam)
                times["reference"].append(CLOCK() - t0)
                agree += same(fast, ref)
                total += 1
        finally:
            psl._reference = False
        for t in shuffled:
            t0 = CLOCK()
            psl.predict(test[t - window: t], lam)
            times["cold"].append(CLOCK() - t0)
        if kernel:  # the numpy path on the same queries (the compiled kernel switched off)
            psl._compiled = False
            try:
                for t, fast in zip(steps, results):
                    t0 = CLOCK()
                    p = psl.predict(test[t - window: t], lam)
                    times["numpy"].append(CLOCK() - t0)
                    assert same(p, fast)
            finally:
                psl._compiled = True
        times["floor"].append(copy_floor(psl))
    out = {k: 1e3 * float(np.median(v)) if v else float("nan") for k, v in times.items()}
    out["agree"], out["total"] = agree, total
    return out


def report(psl: FuzzyPSL, r: dict[str, float]) -> None:
    roots = psl._levels[0].ids.n
    mb = len(psl) * psl.dim * 8 / 1e6
    floor = r["floor"]
    print(f"  library {len(psl)} hypotheses ({roots} roots, longest {psl.max_length}); "
          f"memory floor: copy of {mb:.2f} MB of condition centers {floor:.3f} ms "
          f"({mb / floor:.1f} GB/s)")
    print(f"  predict                 median {r['predict']:.3f} ms/step = {r['predict'] / floor:.2f}x the floor")
    print(f"  predict_with_contexts   median {r['with_contexts']:.3f} ms/step = "
          f"{r['with_contexts'] / floor:.2f}x the floor")
    print(f"  predict, cold (shuffled) median {r['cold']:.3f} ms/step = {r['cold'] / floor:.2f}x the floor")
    if r["numpy"] == r["numpy"]:
        print(f"  predict, numpy path     median {r['numpy']:.3f} ms/step = {r['numpy'] / floor:.2f}x the floor; "
              f"the compiled kernel is {r['numpy'] / r['predict']:.2f}x faster")
    print(f"  reference scan          median {r['reference']:.3f} ms/step = {r['reference'] / floor:.2f}x the floor; "
          f"predict is {r['reference'] / r['predict']:.1f}x faster (cold {r['reference'] / r['cold']:.1f}x); "
          f"identical predictions {r['agree']}/{r['total']}")


def library_state(psl: FuzzyPSL) -> tuple[np.ndarray, ...]:
    n, k = len(psl), len(psl.contexts)
    return (psl._parent.view().copy(), psl._cond.view().copy(), psl._head.view().copy(),
            psl._num[:n, :k].copy(), psl._den[:n, :k].copy())


def same_library(a: tuple[np.ndarray, ...], b: tuple[np.ndarray, ...]) -> bool:
    return all(x.shape == y.shape and np.array_equal(x, y) for x, y in zip(a, b))


def same_trace(a, b) -> bool:
    return a.created == b.created and np.array_equal(a.trust, b.trust) and all(
        (p is None) == (q is None) and (p is None or np.array_equal(p, q)) for p, q in zip(a.predictions, b.predictions))


def learning_at_size(psl: FuzzyPSL, demos: list[np.ndarray], contexts: list[str], ref_demos: int) -> None:
    """Learn ``demos`` into ``psl`` (the fast path) and the first ``ref_demos`` of them into
    copies of it learning with the numpy path and with the reference scan; print the rates
    (CPU time), their ratios and whether the libraries (and traces) are identical."""
    from hpsl.psl import _kernels

    before = len(psl)
    ref_demos = min(ref_demos, len(demos))
    copies = {"numpy": copy.deepcopy(psl), "reference": copy.deepcopy(psl)}
    copies["numpy"]._compiled = False
    copies["reference"]._reference = True
    head = sum(len(d) - 1 for d in demos[:ref_demos])
    total = sum(len(d) - 1 for d in demos)
    t0 = CLOCK()
    traces = [psl.learn(d, context=c) for d, c in zip(demos[:ref_demos], contexts)]
    t_head = CLOCK() - t0
    state = library_state(psl)
    t0 = CLOCK()
    for d, c in zip(demos[ref_demos:], contexts[ref_demos:]):
        psl.learn(d, context=c)
    t_all = t_head + CLOCK() - t0
    fast_name = "compiled" if psl._compiled and _kernels.root_scan() is not None else "numpy"
    print(f"  learning at {before} hypotheses, {fast_name} path: {total} events, {total / t_all:.0f} events/s "
          f"(library {before} -> {len(psl)})")
    rates = {fast_name: head / t_head}
    agree = []
    for name, lib in copies.items():
        if name == fast_name:
            continue
        t0 = CLOCK()
        other = [lib.learn(d, context=c) for d, c in zip(demos[:ref_demos], contexts)]
        rates[name] = head / (CLOCK() - t0)
        agree.append(same_library(state, library_state(lib)) and all(map(same_trace, traces, other)))
    ratios = ", ".join(f"{rates[fast_name] / rates[k]:.1f}x the {k} path" for k in rates if k != fast_name)
    print(f"    same {head} events into copies of the {before}-hypothesis library: "
          + ", ".join(f"{k} {v:.0f} events/s" for k, v in rates.items())
          + f"; {fast_name} = {ratios}; identical libraries and traces: {'yes' if all(agree) else 'NO'}")
    if not all(agree):
        raise SystemExit("the fast path learned a different library than the reference path")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--preset", choices=("controller", "paper", "both"), default="both")
    ap.add_argument("--small", type=int, default=1_000, help="the first library size learning is timed at (0: no)")
    ap.add_argument("--target", type=int, default=30_000, help="library size learning and prediction are timed at")
    ap.add_argument("--big", type=int, default=100_000,
                    help="then grow the library to this size and time learning again, and prediction for the "
                         "controller preset (0: no)")
    ap.add_argument("--episode", type=int, default=1_200, help="events per demonstration")
    ap.add_argument("--at-size", type=int, default=4_800, help="events learned into the grown library")
    ap.add_argument("--ref-demos", type=int, default=1,
                    help="of those demonstrations (one per context), how many the numpy and reference paths learn")
    ap.add_argument("--eps-range", type=float, default=0.25, help="cone width of the laser beams (m)")
    ap.add_argument("--queries", type=int, default=300, help="prediction steps timed per pass")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quick", action="store_true", help="small libraries, few queries")
    ap.add_argument("--clock", choices=("cpu", "wall"), default="cpu",
                    help="time.process_time (default) or time.perf_counter")
    args = ap.parse_args()
    global CLOCK
    CLOCK = time.process_time if args.clock == "cpu" else time.perf_counter
    if args.quick:
        args.small, args.target, args.queries, args.big, args.at_size = 500, 2_000, 60, 0, 1_200

    robot = KompaiLike()
    eps = np.array([0.1, 0.1] + [args.eps_range] * robot.n_beams)
    from hpsl.psl import _kernels

    kernel = _kernels.root_scan()
    if kernel is not None:  # compile (or load from numba's cache) before anything is timed
        kernel(np.zeros((1, 1), np.uint8), 0, 1, np.zeros(1, np.int64), np.zeros((1, 1)), np.zeros((1, 1)),
               np.zeros(1), 1, 0, 1.0, np.zeros(1, np.int64), np.zeros(1))
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, load {load:.1f}; "
          f"python {platform.python_version()}, numpy {np.__version__}, compiled kernel "
          f"{'on (numba)' if kernel is not None else 'off (numpy path)'}; "
          f"{args.clock} clock; D = {eps.size}, {len(BEHAVIORS)} contexts")
    presets = ("controller", "paper") if args.preset == "both" else (args.preset,)
    sizes = sorted({n for n in (args.small, args.target, args.big) if n > 0})
    names = list(BEHAVIORS)
    for preset in presets:
        rng = np.random.default_rng(args.seed)
        world = FakeWorld(furnished_room(), robot, seed=args.seed)
        psl = make_library(preset, eps)
        demo = 0
        for size in sizes:
            print(f"\n{preset} preset: growing to {size} hypotheses")
            learned, dt, demo = grow(psl, world, rng, size, args.episode, demo)
            if learned:
                print(f"  growth: {learned} events in {dt:.1f} s = {learned / dt:.0f} events/s "
                      f"(mean over the growth to {len(psl)} hypotheses)")
            per = max(2, args.at_size // len(names))
            ctx = [names[(demo + i) % len(names)] for i in range(len(names))]
            demos = [wander(world, c, per, rng) for c in ctx]
            learning_at_size(psl, demos, ctx, args.ref_demos)
            demo += len(names)
            if size == args.target or (size == args.big and preset == "controller"):
                test = wander(world, "left-wall", args.queries + psl.max_length + 1, rng)
                report(psl, time_predictions(psl, test, args.queries))


if __name__ == "__main__":
    main()
