"""The ``hpsl`` command.

``hpsl`` alone runs the default job (``hpsl sine``): Paper IV's Case 3 learned online
by discrete PSL against a first-order Markov model, then fuzzy PSL with three
contexts recognising which pattern a stream is in.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time

import numpy as np

# subcommand -> module with configure_parser(parser) and run(args) -> int
_PLUGINS = {
    "teleop": ("hpsl.teleop", "drive a robot from the keyboard and record a demonstration"),
}


def _sine(args: argparse.Namespace) -> int:
    from hpsl.psl import (DiscretePSL, FuzzyPSL, bayesian_responsibilities, recognition_error,
                          template)
    from hpsl.psl.markov import MarkovPredictor
    from hpsl.psl.sequences import quantized_sine

    seq = quantized_sine(duration=args.duration)
    n = len(seq)
    print(f"Case 3 (Paper IV): 0.1 Hz sine, {args.duration:g} s at 20 Hz, 20 levels -> {n} symbols")
    print("online predict-then-learn, one pass:")
    rows = []
    for name, learner in (("PSL", DiscretePSL()), ("Markov-1", MarkovPredictor())):
        t0 = time.perf_counter()
        trace = learner.learn(seq)
        dt = time.perf_counter() - t0
        last = trace.errors[-(len(trace) // 4):]
        rows.append((name, int(trace.accumulated_errors[-1]), 1 - float(last.mean()), len(learner),
                     (n - 1) / dt))
    print(f"  {'model':9s} {'errors':>7s} {'last-quarter acc':>17s} {'library':>8s} {'events/s':>10s}")
    for name, errs, acc, size, rate in rows:
        print(f"  {name:9s} {errs:7d} {acc:17.3f} {size:8d} {rate:10.0f}")

    print("\nfuzzy PSL with three contexts, Bayesian recognition of a switching stream:")
    patterns = {"rising": [0, 1, 2, 3], "falling": [3, 2, 1, 0], "zigzag": [0, 2, 1, 3]}
    rng = np.random.default_rng(args.seed)

    def stream(name: str, length: int) -> np.ndarray:
        p = patterns[name]
        clean = np.array([[p[i % 4]] for i in range(length)], dtype=float)
        return clean + rng.normal(0.0, args.noise, size=clean.shape)

    psl = FuzzyPSL(0.5, alpha_hat=0.8)
    for name in patterns:
        psl.learn(stream(name, 80), context=name)
    segments = ["rising", "zigzag", "falling", "rising"]
    events = np.vstack([stream(s, 60) for s in segments])
    labels = [s for s in segments for _ in range(60)]
    lam = bayesian_responsibilities(psl, events, sigma2=args.sigma2)
    dominant = np.array(psl.contexts)[lam.argmax(axis=1)]
    err = recognition_error(lam, template(labels, psl.contexts))
    print(f"  library {len(psl)} hypotheses; contexts {', '.join(psl.contexts)}")
    for i, s in enumerate(segments):
        seg = dominant[i * 60:(i + 1) * 60]
        hit = np.flatnonzero(seg == s)
        when = f"recognized after {hit[0]} ticks" if hit.size else "not recognized"
        print(f"  segment {i + 1} ({s:7s}): {when}, right on {np.mean(seg == s):.0%} of ticks")
    print(f"  recognition error {err:.3f} (uniform guess: "
          f"{recognition_error(np.ones_like(lam), template(labels, psl.contexts)):.3f})")
    return 0


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="hpsl", description="hierarchical Predictive Sequence Learning")
    sub = ap.add_subparsers(dest="command")
    sine = sub.add_parser("sine", help="the default job: Case 3 sine and a recognition demo")
    sine.add_argument("--duration", type=float, default=200.0, help="seconds of sine (default 200)")
    sine.add_argument("--noise", type=float, default=0.05, help="noise on the fuzzy patterns")
    sine.add_argument("--sigma2", type=float, default=0.5, help="σ² of the responsibility update")
    sine.add_argument("--seed", type=int, default=0)
    sine.set_defaults(func=_sine)
    for name, (module, help_text) in _PLUGINS.items():
        mod = importlib.import_module(module)  # these modules import dartpy/rerun only when run
        p = sub.add_parser(name, help=help_text)
        mod.configure_parser(p)
        p.set_defaults(func=mod.run)
    return ap


def main(argv: list[str] | None = None) -> int:
    ap = _parser()
    args = ap.parse_args(argv)
    if args.command is None:
        args = ap.parse_args(["sine"] + list(argv if argv is not None else sys.argv[1:]))
    return int(args.func(args) or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
