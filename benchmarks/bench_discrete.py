"""Speed of the discrete PSL learner on the sine Case 3 of Paper IV, against baselines.

Prints events per second for learning (predict-then-learn, a fresh library each
repeat) and for prediction (``evaluate`` with the learned library), the library size,
and the ratio against the naive learner of :func:`hpsl.psl.discrete.reference_learn`,
which scans the whole library at every step, measured in the same run. The
first-order Markov baseline's speed and accuracy are printed for reference.

Usage::

    PYTHONPATH=. python benchmarks/bench_discrete.py [--repeats 20] [--periods 20]

``--periods`` sets the length of the sine in 10-second periods (20: Case 3, 4000
events); longer sines grow the library and widen the gap to the naive scan.
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np

from hpsl.psl.discrete import DiscretePSL, reference_learn
from hpsl.psl.markov import MarkovPredictor
from hpsl.psl.sequences import quantized_sine


def best_time(fn, repeats: int) -> tuple[float, object]:
    """Fastest of ``repeats`` runs of ``fn`` (the least disturbed by other load)."""
    best, result = float("inf"), None
    for _ in range(repeats):
        start = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - start)
    return best, result


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20, help="timing repeats (best kept)")
    parser.add_argument("--periods", type=int, default=20,
                        help="sine length in 10 s periods (20 = Case 3)")
    parser.add_argument("--naive-repeats", type=int, default=3,
                        help="repeats of the slow library-scanning baseline")
    args = parser.parse_args(argv)

    seq = quantized_sine(duration=10.0 * args.periods)
    n = len(seq)
    print(f"sine: {n} events, {len(set(seq))} levels; python {platform.python_version()}, "
          f"{platform.machine()}")

    t_learn, psl = best_time(lambda: (lambda d: (d, d.learn(seq)))(DiscretePSL()), args.repeats)
    learner, trace = psl
    t_pred, evaluated = best_time(lambda: learner.evaluate(seq), args.repeats)
    t_naive, (naive_predictions, naive_library) = best_time(
        lambda: reference_learn([seq]), args.naive_repeats)
    t_markov, markov = best_time(lambda: (lambda m: (m, m.learn(seq)))(MarkovPredictor()),
                                 args.repeats)
    markov_model, markov_trace = markov

    # The naive baseline is the specification: the fast learner must agree with it.
    assert naive_predictions[0] == list(trace.predictions)
    assert [(h["body"], h["head"], h["hits"], h["matches"]) for h in naive_library] == \
        [(h.body, h.head, h.hits, h.matches) for h in learner.hypotheses]

    q = len(trace) // 4
    size = np.concatenate([[0], trace.library_size])
    print(f"DiscretePSL learn      {n / t_learn:12,.0f} events/s  ({t_learn * 1e3:.2f} ms)")
    print(f"DiscretePSL evaluate   {n / t_pred:12,.0f} events/s  ({t_pred * 1e3:.2f} ms)")
    print(f"naive scan learn       {n / t_naive:12,.0f} events/s  ({t_naive * 1e3:.2f} ms)")
    print(f"speed-up over naive    {t_naive / t_learn:12.1f} x")
    print(f"Markov learn           {n / t_markov:12,.0f} events/s  ({t_markov * 1e3:.2f} ms)")
    print(f"library size           {len(learner)} hypotheses "
          f"(longest body {max(len(h.body) for h in learner.hypotheses)}); "
          f"added per quarter {np.diff(size[[0, q, 2 * q, 3 * q, len(size) - 1]]).tolist()}")
    print(f"accumulated errors     PSL {int(trace.errors.sum())}, Markov "
          f"{int(markov_trace.errors.sum())} ({len(markov_model)} edges)")
    print(f"right in last quarter  PSL {1 - trace.errors[3 * q:].mean():.1%}, Markov "
          f"{1 - markov_trace.errors[3 * q:].mean():.1%}")
    print(f"re-run, no learning    PSL error rate {evaluated.error_rate:.1%} "
          "(evaluate on the same sine with the final library)")


if __name__ == "__main__":
    main()
