"""Recognition of load-transport-unload (Paper V, Table I): the switching filter against its peers.

The setup is that of ``hpsl.jobs.corridor_recognition_job``: the scripted teacher
demonstrates Load, Corridor and Unload (10 each) with the Khepera-like robot in the
fake corridor world; 10 demonstrations of the whole task are recognized symbol by
symbol and compared with the teacher's labels. Printed per method: the recognition
error (mean over seeds of the mean over the 10 runs), its range over seeds, and the
median and largest switch lag (symbols from a true switch until the argmax names the
new skill).

Methods:

- ``PSLE``, ``PSLH``: Paper V's comparisons with faithful DiscretePSL (nu = 10).
- ``Markov-1 window``: per-skill first-order chains (add-one smoothing), ``λ`` = the
  posterior of the last ``nu`` events under each chain (uniform prior).
- ``kNN window``: bag-of-symbols histogram of the last ``nu`` events, the 5 nearest
  training windows (Euclidean, stride 2) vote.
- ``switch Markov-1``: the switching filter fed by first-order likelihoods (ablation).
- ``switch DPSL-2``: the switching filter fed by faithful DiscretePSL(max_length=2).
- ``switch APSL-2``: the switching filter fed by ArbitratedPSL(eager=2, max_length=2),
  :func:`hpsl.psl.recognition.switching_recognition` with its defaults (stay 0.9995,
  strength 50), then with a lower stay probability (faster switches, weaker holding).

The window peers get the best ``nu`` of 10, 50 and 200 over the same seeds (a choice
in their favour). Then the Bayesian floor (issue 9): ``bayes_responsibility`` with
``floor_mode`` "mix" and "clamp" on the Paper V task (match = 1 where the skill's
PSL predicted the event, else 0) and on a synthetic switching fuzzy stream.

Usage::

    PYTHONPATH=. python benchmarks/bench_recognition.py [--seeds 0 1 2]
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np

from hpsl.psl import (DiscretePSL, FuzzyPSL, bayes_responsibility, bayesian_responsibilities,
                      psle_responsibilities, pslh_responsibilities, recognition_error, template)
from hpsl.psl.arbitrated import ArbitratedPSL
from hpsl.psl.recognition import (fuzzy_likelihoods, predictive_likelihoods, switch_lags,
                                  switching_recognition, switching_responsibilities)

SKILLS = ("Load", "Corridor", "Unload")
WINDOWS = (10, 50, 200)


def paper5_task(seed: int, demos: int = 10, tests: int = 10):
    """Training runs per skill and (run, template) per whole-task test, as the job builds them."""
    from hpsl.robots import KheperaLike
    from hpsl.teacher import Teacher, corridor_tasks
    from hpsl.worlds import FakeWorld, corridor

    robot = KheperaLike()
    teacher = Teacher(FakeWorld(corridor(), robot, seed=seed), seed=seed)
    tasks = corridor_tasks()
    runs = {s: [robot.symbols(d.events) for d in teacher.demonstrations(tasks[s], n=demos)]
            for s in SKILLS}
    names = {s.lower(): s for s in SKILLS}
    out = []
    for d in teacher.demonstrations(tasks["LoadTransportUnload"], n=tests):
        seq = robot.symbols(d.events)
        # the run is y_0, u_1, y_1, ...: u_t and y_t both belong to step t
        labels = [d.step_labels[0]] + [lab for lab in d.step_labels[1:] for _ in (0, 1)]
        out.append((seq, template([names[lab] for lab in labels], SKILLS)))
    return runs, out


# --------------------------------------------------------------------------- peers

class Markov1:
    """First-order chain with add-one smoothing over the symbols seen in any skill."""

    def __init__(self, runs, vocabulary: int):
        self.counts: dict = {}
        self.v = vocabulary
        for seq in runs:
            for a, b in zip(seq, seq[1:]):
                row = self.counts.setdefault(a, {})
                row[b] = row.get(b, 0) + 1
        self.totals = {a: sum(r.values()) for a, r in self.counts.items()}

    def log_likelihoods(self, seq) -> np.ndarray:
        out = np.full(len(seq), -np.log(self.v))
        for t in range(1, len(seq)):
            row = self.counts.get(seq[t - 1], {})
            out[t] = np.log((row.get(seq[t], 0) + 1) / (self.totals.get(seq[t - 1], 0) + self.v))
        return out


def markov_window(chains, seq, nu: int) -> np.ndarray:
    ll = np.stack([c.log_likelihoods(seq) for c in chains], axis=1)
    c = np.cumsum(np.vstack([np.zeros((1, ll.shape[1])), ll]), axis=0)
    t = np.arange(1, len(seq) + 1)
    win = c[t] - c[np.maximum(0, t - nu)]
    win -= win.max(axis=1, keepdims=True)
    p = np.exp(win)
    return p / p.sum(axis=1, keepdims=True)


def markov_switch(chains, seq, stay: float) -> np.ndarray:
    ll = np.stack([c.log_likelihoods(seq) for c in chains], axis=1)
    return switching_responsibilities(np.exp(ll), stay)


class KnnWindows:
    """k nearest training windows by their normalised bag-of-symbols histogram."""

    def __init__(self, runs: dict, nu: int, vocab: dict, k: int = 5, stride: int = 2):
        self.nu, self.vocab, self.k = nu, vocab, k
        feats, labels = [], []
        for b, s in enumerate(SKILLS):
            for seq in runs[s]:
                h = self.histograms(seq)
                feats.append(h[nu - 1::stride] if len(seq) >= nu else h[-1:])
                labels.extend([b] * len(feats[-1]))
        self.x = np.vstack(feats)
        self.y = np.asarray(labels)
        self.x2 = (self.x ** 2).sum(axis=1)

    def histograms(self, seq) -> np.ndarray:
        onehot = np.zeros((len(seq), len(self.vocab) + 1))
        onehot[np.arange(len(seq)), [self.vocab.get(e, len(self.vocab)) for e in seq]] = 1.0
        c = np.cumsum(np.vstack([np.zeros((1, onehot.shape[1])), onehot]), axis=0)
        t = np.arange(1, len(seq) + 1)
        lo = np.maximum(0, t - self.nu)
        return (c[t] - c[lo]) / (t - lo)[:, None]

    def responsibilities(self, seq) -> np.ndarray:
        q = self.histograms(seq)
        d = (q ** 2).sum(axis=1)[:, None] + self.x2[None, :] - 2.0 * q @ self.x.T
        nearest = np.argpartition(d, self.k, axis=1)[:, :self.k]
        votes = np.zeros((len(seq), len(SKILLS)))
        for j in range(self.k):
            votes[np.arange(len(seq)), self.y[nearest[:, j]]] += 1.0
        return votes / self.k


# --------------------------------------------------------------------------- the run

def evaluate(lams, tests) -> tuple[float, list[int]]:
    errs, lags = [], []
    for lam, (_, truth) in zip(lams, tests):
        errs.append(recognition_error(lam, truth))
        lags.extend(switch_lags(lam, truth))
    return float(np.mean(errs)), lags


def discrete_bayes(libraries, seq, sigma2: float, floor: float, mode: str) -> np.ndarray:
    """Eq. 11 on a discrete task: match 1 where the skill's PSL predicted the event."""
    lam = np.full(len(libraries), 1.0 / len(libraries))
    out = np.empty((len(seq), len(libraries)))
    out[0] = lam
    windows = [max(len(h.body) for h in lib.hypotheses) for lib in libraries]
    for t in range(1, len(seq)):
        m = [1.0 if lib.predict(seq[max(0, t - w):t]) == seq[t] else 0.0
             for lib, w in zip(libraries, windows)]
        lam = bayes_responsibility(lam, m, sigma2, floor, mode)
        out[t] = lam
    return out


def fuzzy_switching_stream():
    """Three patterns over one value, 5 segments of 60 events (tests/psl/test_recognition.py)."""
    patterns = {"up": [0, 1, 2, 3], "down": [3, 2, 1, 0], "zig": [0, 2, 1, 3]}
    segments = ["up", "zig", "down", "up", "zig"]
    psl = FuzzyPSL(0.5)
    for name, p in patterns.items():
        psl.learn(np.array([[p[i % 4]] for i in range(40)], dtype=float), context=name)
    events = np.vstack([np.array([[patterns[s][i % 4]] for i in range(60)], dtype=float)
                        for s in segments])
    truth = template([s for s in segments for _ in range(60)], list(psl.contexts))
    return psl, events, truth


def holding_error(lam, truth, settle: int = 20) -> float:
    """Mean |λ - λ'| over the steps at least ``settle`` after a switch (and after t = 0)."""
    label = truth.argmax(axis=1)
    since = np.zeros(len(label), dtype=int)
    for t in range(1, len(label)):
        since[t] = 0 if label[t] != label[t - 1] else since[t - 1] + 1
    keep = since >= settle
    keep[:settle] = False
    return float(np.abs(lam[keep] - truth[keep]).mean())


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    args = parser.parse_args(argv)
    print(f"Python {platform.python_version()} on {platform.machine()}; seeds {args.seeds}")
    t_start = time.perf_counter()
    table: dict[str, list] = {}

    def add(name, seed_err, lags):
        row = table.setdefault(name, [[], []])
        row[0].append(seed_err)
        row[1].extend(lags)

    floor_rows: dict[str, list] = {}
    for seed in args.seeds:
        t0 = time.perf_counter()
        runs, tests = paper5_task(seed)
        alone = {s: DiscretePSL() for s in SKILLS}
        together = DiscretePSL()
        for s in SKILLS:
            alone[s].learn_many(runs[s])
            together.learn_many(runs[s])
        add("PSLE (nu 10)", *evaluate([psle_responsibilities(alone, q, nu=10) for q, _ in tests],
                                       tests))
        add("PSLH (nu 10)", *evaluate([pslh_responsibilities(together, runs, q, nu=10)
                                       for q, _ in tests], tests))
        vocab = {e: i for i, e in enumerate(
            dict.fromkeys(e for s in SKILLS for r in runs[s] for e in r))}
        chains = [Markov1(runs[s], len(vocab) + 1) for s in SKILLS]  # +1: any unseen symbol
        for nu in WINDOWS:
            add(f"Markov-1 window (nu {nu})",
                *evaluate([markov_window(chains, q, nu) for q, _ in tests], tests))
            knn = KnnWindows(runs, nu, vocab)
            add(f"kNN window (nu {nu})",
                *evaluate([knn.responsibilities(q) for q, _ in tests], tests))
        add("switch Markov-1", *evaluate([markov_switch(chains, q, 0.9995) for q, _ in tests],
                                         tests))
        dpsl2 = {s: DiscretePSL(max_length=2) for s in SKILLS}
        apsl2 = {s: ArbitratedPSL(eager=2, max_length=2) for s in SKILLS}
        for s in SKILLS:
            dpsl2[s].learn_many(runs[s])
            apsl2[s].learn_many(runs[s])
        add("switch DPSL-2", *evaluate([switching_recognition(dpsl2, q) for q, _ in tests],
                                       tests))
        add("switch APSL-2", *evaluate([switching_recognition(apsl2, q) for q, _ in tests],
                                       tests))
        likes = [predictive_likelihoods(apsl2, q, strength=50.0) for q, _ in tests]
        for stay in (0.99, 0.998):  # the price of a faster switch
            add(f"switch APSL-2, stay {stay}",
                *evaluate([switching_responsibilities(lk, stay) for lk in likes], tests))
        libs = list(alone.values())
        for sigma2 in (5.0, 0.5, 0.05):
            for mode in ("mix", "clamp"):
                lams = [discrete_bayes(libs, q, sigma2, 1e-3, mode) for q, _ in tests]
                err, lags = evaluate(lams, tests)
                hold = float(np.mean([holding_error(l, tr, 40) for l, (_, tr) in zip(lams, tests)]))
                r = floor_rows.setdefault(f"sigma2 {sigma2:g}, {mode}", [[], [], []])
                r[0].append(err)
                r[1].extend(lags)
                r[2].append(hold)
        print(f"  seed {seed}: {time.perf_counter() - t0:.1f} s", flush=True)

    print("\nPaper V task: recognition error (mean over seeds; range over seeds), switch lag "
          "in symbols (median / max over all switches); paper: PSLH 0.147, PSLE 0.217; "
          f"uniform guess {2 * 2 / 9:.3f}")
    best = {}
    for name, (errs, lags) in table.items():
        family = name.split(" (nu")[0]
        if family not in best or np.mean(errs) < np.mean(table[best[family]][0]):
            best[family] = name
    for name, (errs, lags) in table.items():
        mark = "" if " (nu" not in name or best[name.split(" (nu")[0]] == name else "  (not best nu)"
        print(f"  {name:28s} {np.mean(errs):.3f}  ({min(errs):.3f}-{max(errs):.3f})   "
              f"lag {np.median(lags):5.1f} / {max(lags):3d}{mark}")
    print("\nBayesian floor on the Paper V task (floor 1e-3, match = PSL predicted the event): "
          "error, lag median / max, holding error (>= 40 symbols after a switch)")
    for name, (errs, lags, hold) in floor_rows.items():
        print(f"  {name:22s} {np.mean(errs):.3f}   lag {np.median(lags):5.1f} / {max(lags):3d}"
              f"   holding {np.mean(hold):.4f}")

    psl, events, truth = fuzzy_switching_stream()
    print("\nBayesian floor on a synthetic switching fuzzy stream (3 patterns, 5 segments of 60, "
          "floor 1e-3): error, switch lags, holding error (>= 20 after a switch), "
          "smallest share held by a losing context")
    for sigma2 in (5.0, 0.5, 0.05):
        for mode in ("mix", "clamp"):
            lam = bayesian_responsibilities(psl, events, sigma2=sigma2, floor=1e-3,
                                            floor_mode=mode)
            print(f"  sigma2 {sigma2:<5g} {mode:6s} {recognition_error(lam, truth):.4f}   "
                  f"lags {switch_lags(lam, truth)}   holding {holding_error(lam, truth):.4f}   "
                  f"min share {lam[20:].min():.4f}")
        lam = switching_responsibilities(fuzzy_likelihoods(psl, events, sigma2), 0.99)
        print(f"  sigma2 {sigma2:<5g} switch {recognition_error(lam, truth):.4f}   "
              f"lags {switch_lags(lam, truth)}   holding {holding_error(lam, truth):.4f}   "
              f"(switching filter, stay 0.99)")
    print(f"\ntotal {time.perf_counter() - t_start:.0f} s")


if __name__ == "__main__":
    main()
