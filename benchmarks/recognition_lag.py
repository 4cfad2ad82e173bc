"""Where the segment recognizer's switch lag on Paper V's task comes from.

For each seed the task is built as ``hpsl experiment recognition`` builds it (10
demonstrations per skill, 10 whole-task tests) and the recognizer's settings are
chosen by its leave-one-out on the training demonstrations (``--fixed``: seed 0's
choice for every seed, faster). Per kind of switch (Load -> Corridor, Corridor ->
Unload) it prints, median over the seeds' switches:

- ``lag``: symbols until the online argmax first names the new skill
  (:func:`hpsl.psl.switch_lags`, what the experiment's table reports);
- ``lag, held 20``: until the argmax names it and keeps it for 20 symbols;
- ``evidence``: until the log-likelihood ratio of the events since the switch (new
  skill against old, the recognizer's own likelihoods) first turns positive;
  ``evidence, held 20``: until it turns positive and stays so for 20 symbols
  (:func:`hpsl.psl.evidence_lags`);
- ``LLR after 5 / 10 / 20``: that log-likelihood ratio (nats) 5, 10 and 20 symbols
  after the switch. An online filter does not know when a switch happens: to name the
  new skill within ``k`` symbols it must weigh that evidence against the prior odds of
  a switch just then (``log`` of about 1/800 per symbol for these segment lengths,
  -6.7 nats, unless a duration model knows better);

then the error and lag of other filters on the same likelihoods (wider durations, a
constant switching prior, sharper likelihoods): how far the lag can be bought down,
and at what error.

    python benchmarks/recognition_lag.py [--seeds 0 1 2 3] [--fixed]
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3])
    ap.add_argument("--fixed", action="store_true",
                    help="seed 0's leave-one-out choice (order 3, strength 50, temper 0.7, spread 0.05) for every seed")
    args = ap.parse_args(argv)

    from hpsl.experiments.recognition import RECOGNIZER_GRID, paper5_task
    from hpsl.psl import (SwitchingRecognizer, duration_hazards, evidence_lags, recognition_error,
                          segment_responsibilities, switch_lags, switching_responsibilities)

    print(f"Python {platform.python_version()} on {platform.machine()}; seeds {args.seeds}"
          + (" (fixed settings)" if args.fixed else " (settings by leave-one-out per seed)"))
    t0 = time.perf_counter()
    kinds = ("Load -> Corridor", "Corridor -> Unload")
    measures = ("lag", "lag, held 20", "evidence", "evidence, held 20", "LLR after 5", "LLR after 10", "LLR after 20")
    found = {m: {k: [] for k in kinds} for m in measures}
    variants: dict[str, tuple[list[float], list[int], list[int]]] = {}
    ties, rows = 0, 0
    for seed in args.seeds:
        runs, cases = paper5_task(seed)
        if args.fixed:
            rec = SwitchingRecognizer(order=3, strength=50.0, temper=0.7, spread=0.05).fit(runs)
        else:
            rec = SwitchingRecognizer().fit(runs, grid=RECOGNIZER_GRID)
        lengths = [[len(r) for r in rs] for rs in runs.values()]
        filters = {"the recognizer (online)": lambda like: segment_responsibilities(like, rec.hazards)}
        for spread in (0.1, 0.2, 0.4):
            haz = duration_hazards(lengths, spread)
            filters[f"durations, spread {spread}"] = lambda like, h=haz: segment_responsibilities(like, h)
        for stay in (0.998, 0.99, 0.97, 0.9):
            filters[f"constant stay {stay}"] = lambda like, s=stay: switching_responsibilities(like, s)
        for power in (1.5, 2.0, 3.0):
            filters[f"durations as chosen, likelihood ^ {power}"] = \
                lambda like, p=power: segment_responsibilities(like ** p, rec.hazards)
        for q, truth in cases:
            like = rec.likelihoods(q)
            lam = segment_responsibilities(like, rec.hazards)
            top = np.sort(lam, axis=1)
            ties += int(np.sum(top[:, -1] - top[:, -2] < 1e-9))
            rows += len(lam)
            per = {"lag": switch_lags(lam, truth), "lag, held 20": switch_lags(lam, truth, hold=20),
                   "evidence": evidence_lags(like, truth), "evidence, held 20": evidence_lags(like, truth, hold=20)}
            logl = np.log(like)
            label = truth.argmax(axis=1)
            for k in (5, 10, 20):
                per[f"LLR after {k}"] = [float(np.sum(logl[s:s + k, label[s]] - logl[s:s + k, label[s - 1]]))
                                         for s in (np.flatnonzero(np.diff(label)) + 1).tolist()]
            for m, lags in per.items():
                for i, lag in enumerate(lags):
                    found[m][kinds[i % 2]].append(lag)
            for name, f in filters.items():
                out = f(like)
                errs, lg, held = variants.setdefault(name, ([], [], []))
                errs.append(recognition_error(out, truth))
                lg.extend(switch_lags(out, truth))
                held.extend(switch_lags(out, truth, hold=20))
        print(f"  seed {seed}: settings {rec.settings} ({time.perf_counter() - t0:.0f} s)", flush=True)

    n = sum(len(v) for v in found["lag"].values())
    print(f"\nmedian (max) in symbols over {n} switches ({n // 2} of each kind); LLR: median (range) in nats\n")
    print("| switch | " + " | ".join(measures) + " |")
    print("|---|" + "---|" * len(measures))
    for k in kinds + ("all",):
        cells = []
        for m in measures:
            v = np.array(sum(found[m].values(), []) if k == "all" else found[m][k])
            cells.append(f"{np.median(v):.1f} ({v.min():.1f} to {v.max():.1f})" if m.startswith("LLR")
                         else f"{np.median(v):.1f} ({v.max()})")
        print(f"| {k} | " + " | ".join(cells) + " |")
    print("\n| filter on the same likelihoods | error | lag median (L->C / C->U) | lag held 20, median |")
    print("|---|---|---|---|")
    for name, (errs, lg, held) in variants.items():
        lg_a = np.array(lg)
        print(f"| {name} | {np.mean(errs):.3f} | {np.median(lg_a):.1f} ({np.median(lg_a[0::2]):.1f} / "
              f"{np.median(lg_a[1::2]):.1f}) | {np.median(held):.1f} |")
    print(f"\nrows of the recognizer's λ whose top two shares lie within 1e-9: {ties} of {rows}")
    print(f"\ntotal {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
