"""Paper V table I: recognizing load-transport-unload's skills, PSL against its peers.

:func:`corridor_recognition_job` is ``hpsl recognize`` (one seed); ``hpsl experiment
recognition`` runs :func:`recognition_table` over four seeds into a run folder
(``--quick``: one seed, two demonstrations per skill, one test run).

Methods, all on the same symbol streams (``docs/recognition.md``):

- ``PSLE``, ``PSLH``: Paper V's comparisons with faithful DiscretePSL (window ``nu``).
- ``segments``: :class:`hpsl.psl.SwitchingRecognizer`, each skill's PSL predictive
  likelihood in the explicit-duration switching filter, its settings chosen by
  leave-one-out over the training demonstrations only (online: row ``t`` uses events
  up to ``t``); ``segments, lag L``: the same, fixed-lag smoothed (row ``t`` waits
  for event ``t + L``: not online).
- ``switching``: the constant-``stay`` filter of the previous release
  (:func:`hpsl.psl.switching_recognition`, settings chosen on seed 0's tests).
- peers: ``Markov-1 window`` (per-skill first-order chains, posterior of the last
  ``nu`` events), ``kNN window`` (bag of symbols of the last ``nu`` events, 5 nearest
  training windows), ``HMM`` (hmmlearn: one categorical HMM per skill, composed into
  one switching HMM, forward filter; needs ``hpsl[peers]``, skipped without it).
  Each peer is shown with the best of its settings on the tests (a choice in its favour).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

__all__ = ["corridor_recognition_job", "recognition_table", "paper5_task", "RECOGNIZER_GRID", "run",
           "SUMMARY", "MarkovWindow", "KnnWindow", "SkillHMM"]

SUMMARY = "Paper V table I: recognition of load-transport-unload (Khepera corridor), PSL and its peers"
Printer = Callable[[str], None]
SKILLS = ("Load", "Corridor", "Unload")
RECOGNIZER_GRID = {"order": (2, 3), "strength": (20.0, 50.0), "temper": (1.0, 0.7), "spread": (0.05, 0.1)}
"""The settings :class:`hpsl.psl.SwitchingRecognizer` chooses from, by leave-one-out on the training demonstrations."""
WINDOWS = (10, 50, 200)
HMM_STATES = (4, 8)


def paper5_task(seed: int, demos: int = 10, tests: int = 10):
    """Training runs per skill and ``(run, template)`` per whole-task test.

    The scripted teacher demonstrates Load, Corridor and Unload (``demos`` each) with the
    Khepera-like robot in the fake corridor world, then ``tests`` runs of the whole task;
    the template comes from the teacher's per-step labels.
    """
    from hpsl.psl import template
    from hpsl.robots import KheperaLike
    from hpsl.teacher import Teacher, corridor_tasks
    from hpsl.worlds import FakeWorld, corridor

    robot = KheperaLike()
    teacher = Teacher(FakeWorld(corridor(), robot, seed=seed), seed=seed)
    tasks = corridor_tasks()
    runs = {s: [robot.symbols(d.events) for d in teacher.demonstrations(tasks[s], n=demos)] for s in SKILLS}
    names = {s.lower(): s for s in SKILLS}
    out = []
    for d in teacher.demonstrations(tasks["LoadTransportUnload"], n=tests):
        seq = robot.symbols(d.events)
        # the run is y_0, u_1, y_1, ...: u_t and y_t both belong to step t
        labels = [d.step_labels[0]] + [lab for lab in d.step_labels[1:] for _ in (0, 1)]
        out.append((seq, template([names[lab] for lab in labels], SKILLS)))
    return runs, out


# --------------------------------------------------------------------------- peers

def _vocabulary(runs: Mapping[str, Sequence[Sequence]]) -> dict:
    return {e: i for i, e in enumerate(dict.fromkeys(e for rs in runs.values() for r in rs for e in r))}


class MarkovWindow:
    """Per-skill first-order chains (add-one smoothing); ``λ`` = the posterior of the last ``nu`` events."""

    def __init__(self, runs: Mapping[str, Sequence[Sequence]]):
        vocab = _vocabulary(runs)
        self.v = len(vocab) + 1  # + any unseen symbol
        self.chains = []
        for rs in runs.values():
            counts: dict = {}
            for seq in rs:
                for a, b in zip(seq, seq[1:]):
                    row = counts.setdefault(a, {})
                    row[b] = row.get(b, 0) + 1
            self.chains.append((counts, {a: sum(r.values()) for a, r in counts.items()}))

    def log_likelihoods(self, seq) -> np.ndarray:
        out = np.full((len(seq), len(self.chains)), -np.log(self.v))
        for b, (counts, totals) in enumerate(self.chains):
            for t in range(1, len(seq)):
                row = counts.get(seq[t - 1], {})
                out[t, b] = np.log((row.get(seq[t], 0) + 1) / (totals.get(seq[t - 1], 0) + self.v))
        return out

    def responsibilities(self, seq, nu: int) -> np.ndarray:
        ll = self.log_likelihoods(seq)
        c = np.cumsum(np.vstack([np.zeros((1, ll.shape[1])), ll]), axis=0)
        t = np.arange(1, len(seq) + 1)
        win = c[t] - c[np.maximum(0, t - nu)]
        p = np.exp(win - win.max(axis=1, keepdims=True))
        return p / p.sum(axis=1, keepdims=True)


class KnnWindow:
    """The ``k`` nearest training windows by their bag-of-symbols histogram vote."""

    def __init__(self, runs: Mapping[str, Sequence[Sequence]], nu: int, k: int = 5, stride: int = 2):
        self.nu, self.k = nu, k
        self.vocab = _vocabulary(runs)
        self.behaviors = len(runs)
        feats, labels = [], []
        for b, rs in enumerate(runs.values()):
            for seq in rs:
                h = self._histograms(seq)
                feats.append(h[nu - 1::stride] if len(seq) >= nu else h[-1:])
                labels.extend([b] * len(feats[-1]))
        self.x = np.vstack(feats)
        self.y = np.asarray(labels)
        self.x2 = (self.x ** 2).sum(axis=1)

    def _histograms(self, seq) -> np.ndarray:
        onehot = np.zeros((len(seq), len(self.vocab) + 1))
        onehot[np.arange(len(seq)), [self.vocab.get(e, len(self.vocab)) for e in seq]] = 1.0
        c = np.cumsum(np.vstack([np.zeros((1, onehot.shape[1])), onehot]), axis=0)
        t = np.arange(1, len(seq) + 1)
        lo = np.maximum(0, t - self.nu)
        return (c[t] - c[lo]) / (t - lo)[:, None]

    def responsibilities(self, seq) -> np.ndarray:
        q = self._histograms(seq)
        d = (q ** 2).sum(axis=1)[:, None] + self.x2[None, :] - 2.0 * q @ self.x.T
        k = min(self.k, len(self.y))
        nearest = np.argpartition(d, k - 1, axis=1)[:, :k]
        votes = np.zeros((len(seq), self.behaviors))
        for j in range(k):
            votes[np.arange(len(seq)), self.y[nearest[:, j]]] += 1.0
        return votes / k


def hmmlearn_available() -> bool:
    try:
        import hmmlearn.hmm  # noqa: F401
    except ImportError:
        return False
    return True


class SkillHMM:
    """One categorical HMM per skill (hmmlearn, EM), composed into one switching HMM.

    The composed model's states are all skills' states; from one event to the next
    it stays within the skill's HMM with probability ``stay`` (that HMM's own
    transitions) or enters another skill (that skill's start distribution). ``λ`` is
    the forward filter's mass per skill. Emissions get a pseudo-count of ``1e-3`` per
    symbol (an unseen symbol is not impossible).
    """

    def __init__(self, runs: Mapping[str, Sequence[Sequence]], states: int = 8, seed: int = 0,
                 n_iter: int = 30):
        from hmmlearn.hmm import CategoricalHMM

        self.vocab = _vocabulary(runs)
        v = len(self.vocab) + 1
        self.models = []
        for rs in runs.values():
            x = np.concatenate([[self.vocab[e] for e in r] for r in rs]).reshape(-1, 1)
            m = CategoricalHMM(n_components=states, n_iter=n_iter, random_state=seed, n_features=v,
                               init_params="ste", params="ste")
            m.fit(x, lengths=[len(r) for r in rs])
            emit = m.emissionprob_ + 1e-3
            self.models.append((m.startprob_, m.transmat_, emit / emit.sum(axis=1, keepdims=True)))

    def responsibilities(self, seq, stay: float = 0.9995) -> np.ndarray:
        B = len(self.models)
        sizes = [s.size for s, _, _ in self.models]
        cut = np.cumsum([0] + sizes)
        S = cut[-1]
        trans = np.zeros((S, S))
        start = np.concatenate([s for s, _, _ in self.models]) / B
        for b, (s, a, _) in enumerate(self.models):
            lo, hi = cut[b], cut[b + 1]
            trans[lo:hi, lo:hi] = stay * a
            for o, (s2, _, _) in enumerate(self.models):
                if o != b:
                    trans[lo:hi, cut[o]:cut[o + 1]] = (1.0 - stay) / (B - 1) * s2[None, :]
        emit = np.vstack([e for _, _, e in self.models])  # (S, V)
        x = [self.vocab.get(e, emit.shape[1] - 1) for e in seq]
        alpha = start * emit[:, x[0]]
        alpha /= alpha.sum()
        out = np.empty((len(seq), B))
        for t in range(len(seq)):
            if t:
                alpha = (alpha @ trans) * emit[:, x[t]]
                alpha /= alpha.sum()
            out[t] = [alpha[cut[b]:cut[b + 1]].sum() for b in range(B)]
        return out


# --------------------------------------------------------------------------- the table

HOLD = 20
"""Symbols the argmax must keep the new skill for the "held" lag (:func:`hpsl.psl.switch_lags`)."""


def _score(lams, tests) -> tuple[float, list[float], list[int], list[int]]:
    from hpsl.psl import recognition_error, switch_lags

    errs, lags, held = [], [], []
    for lam, (_, truth) in zip(lams, tests):
        errs.append(recognition_error(lam, truth))
        lags.extend(switch_lags(lam, truth))
        held.extend(switch_lags(lam, truth, hold=HOLD))
    return float(np.mean(errs)), errs, lags, held


def recognition_table(seed: int, *, demos: int = 10, tests: int = 10, nu: int = 10, lags: Sequence[int] = (25, 50),
                      peers: bool = True, grid: Mapping[str, Sequence] | None = None,
                      echo: Printer = print) -> dict[str, Any]:
    """Every method of this module on one seed's Paper V task.

    Returns ``{"methods": {name: {"error", "per_run", "lags", "held_lags"}}, "settings": the
    recognizer's chosen settings, "cv": its leave-one-out score, "seconds": {...}}``.
    Peers with settings (``nu``, HMM states) appear once per setting; the caller picks
    the best (:func:`best_of`).
    """
    from hpsl.psl import (ArbitratedPSL, DiscretePSL, SwitchingRecognizer, psle_responsibilities,
                          pslh_responsibilities, switching_recognition)

    timing: dict[str, float] = {}
    t0 = time.perf_counter()
    runs, cases = paper5_task(seed, demos, tests)
    timing["task"] = time.perf_counter() - t0
    methods: dict[str, dict[str, Any]] = {}

    def add(name: str, lams) -> None:
        err, per, lg, held = _score(lams, cases)
        methods[name] = {"error": err, "per_run": per, "lags": lg, "held_lags": held}

    t0 = time.perf_counter()
    alone, together = {}, DiscretePSL()
    for s in SKILLS:
        alone[s] = DiscretePSL()
        alone[s].learn_many(runs[s])
        together.learn_many(runs[s])
    add(f"PSLE (nu {nu})", [psle_responsibilities(alone, q, nu=nu) for q, _ in cases])
    add(f"PSLH (nu {nu})", [pslh_responsibilities(together, runs, q, nu=nu) for q, _ in cases])
    timing["PSLE, PSLH"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    rec = SwitchingRecognizer().fit(runs, grid=RECOGNIZER_GRID if grid is None else grid)
    timing["segments: choosing settings"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    add("segments (online)", [rec.responsibilities(q) for q, _ in cases])
    timing["segments: online"] = time.perf_counter() - t0
    for lag in lags:
        t0 = time.perf_counter()
        add(f"segments, lag {lag} (not online)", [rec.responsibilities(q, lag=lag) for q, _ in cases])
        timing[f"segments: lag {lag}"] = time.perf_counter() - t0
    flat = SwitchingRecognizer(durations=False, **{k: v for k, v in rec.settings.items() if k != "stay"})
    flat.fit(runs, grid={"stay": (0.999, 0.9995, 0.9998)})
    add("same likelihoods, constant stay (ablation)", [flat.responsibilities(q) for q, _ in cases])

    short = {}
    for s in SKILLS:
        short[s] = ArbitratedPSL(eager=2, max_length=2)
        short[s].learn_many(runs[s])
    add("switching (previous release)", [switching_recognition(short, q) for q, _ in cases])

    if peers:
        t0 = time.perf_counter()
        chains = MarkovWindow(runs)
        for w in WINDOWS:
            add(f"Markov-1 window (nu {w})", [chains.responsibilities(q, w) for q, _ in cases])
            knn = KnnWindow(runs, w)
            add(f"kNN window (nu {w})", [knn.responsibilities(q) for q, _ in cases])
        timing["Markov-1, kNN"] = time.perf_counter() - t0
        if hmmlearn_available():
            t0 = time.perf_counter()
            for n in HMM_STATES:
                hmm = SkillHMM(runs, states=n, seed=seed)
                add(f"HMM (states {n})", [hmm.responsibilities(q) for q, _ in cases])
            timing["HMM"] = time.perf_counter() - t0
        else:
            echo("  HMM peer skipped: hmmlearn is not installed (pip install 'hpsl[peers]')")
    return {"methods": methods, "settings": dict(rec.settings), "cv": rec.cv[0][1] if rec.cv else None,
            "seconds": timing}


def _by_kind(lags: Sequence[int]) -> str:
    """Median lag of the first and of the second switch of every test (Load -> Corridor, Corridor -> Unload)."""
    lg = np.asarray(lags)
    if lg.size < 2 or lg.size % 2:
        return "-"
    return f"{np.median(lg[0::2]):.1f} / {np.median(lg[1::2]):.1f}"


def best_of(errors: Mapping[str, Sequence[float]]) -> dict[str, str]:
    """Per family (the name before `` (``), the member with the lowest mean error."""
    best: dict[str, str] = {}
    for name, errs in errors.items():
        fam = name.split(" (")[0] if name.split(" (")[0] in ("Markov-1 window", "kNN window", "HMM") else name
        if fam not in best or np.mean(errs) < np.mean(errors[best[fam]]):
            best[fam] = name
    return best


def corridor_recognition_job(*, demos_per_skill: int = 10, tests: int = 10, nu: int = 10,
                             seed: int = 0, echo: Printer = print) -> dict[str, Any]:
    """Recognize the skills of load-transport-unload (Paper V, Table I) on one seed:
    PSLE, PSLH, the segment recognizer (:class:`hpsl.psl.SwitchingRecognizer`, settings
    chosen on the training demonstrations) and the previous switching recognizer.

    Returns ``{"errors": {method: mean error}, "per_run": {method: [error per test]},
    "settings": ...}`` with methods ``PSLE``, ``PSLH``, ``segments``, ``switching``.
    """
    from hpsl.psl import (ArbitratedPSL, DiscretePSL, SwitchingRecognizer, psle_responsibilities,
                          pslh_responsibilities, recognition_error, switch_lags, switching_recognition)

    if demos_per_skill < 1 or tests < 1:
        raise ValueError("demos_per_skill and tests must be >= 1")
    t0 = time.perf_counter()
    runs, cases = paper5_task(seed, demos_per_skill, tests)
    echo(f"Paper V recognition: {demos_per_skill} demonstrations of each of {', '.join(SKILLS)}, "
         f"{tests} of the whole task (Khepera-like robot, fake corridor world, "
         f"{time.perf_counter() - t0:.1f} s)")
    alone, together = {}, DiscretePSL()
    for s in SKILLS:
        alone[s] = DiscretePSL()
        alone[s].learn_many(runs[s])
        together.learn_many(runs[s])
    short = {}
    for s in SKILLS:
        short[s] = ArbitratedPSL(eager=2, max_length=2)
        short[s].learn_many(runs[s])
    rec = None
    if demos_per_skill >= 2:
        t0 = time.perf_counter()
        rec = SwitchingRecognizer().fit(runs, grid=RECOGNIZER_GRID)
        echo(f"  segment recognizer: settings {rec.settings} chosen by leave-one-out on the training "
             f"demonstrations ({time.perf_counter() - t0:.1f} s)")
    else:
        echo("  segment recognizer: one demonstration per skill, no leave-one-out; default settings")
        rec = SwitchingRecognizer().fit(runs)
    errors: dict[str, list[float]] = {"PSLE": [], "PSLH": [], "segments": [], "switching": []}
    lags: list[int] = []
    for seq, truth in cases:
        errors["PSLE"].append(recognition_error(psle_responsibilities(alone, seq, nu=nu), truth))
        errors["PSLH"].append(recognition_error(pslh_responsibilities(together, runs, seq, nu=nu), truth))
        lam = rec.responsibilities(seq)
        errors["segments"].append(recognition_error(lam, truth))
        lags.extend(switch_lags(lam, truth))
        errors["switching"].append(recognition_error(switching_recognition(short, seq), truth))
    b = len(SKILLS)
    echo(f"  recognition error over {tests} runs (window nu = {nu}; uniform guess "
         f"{2 * (b - 1) / b**2:.3f}; Paper V: PSLH 0.147, PSLE 0.217):")
    for method, errs in errors.items():
        echo(f"    {method}: {np.mean(errs):.3f} (runs {min(errs):.3f}-{max(errs):.3f})")
    echo(f"  segments, online: median switch lag {np.median(lags):.1f} symbols (max {max(lags)}; "
         f"Load -> Corridor / Corridor -> Unload {_by_kind(lags)})")
    return {"errors": {m: float(np.mean(e)) for m, e in errors.items()}, "per_run": errors,
            "settings": dict(rec.settings), "lags": lags}


def run(*, quick: bool = False, workers: int | None = None, engine: str = "process",
        out: str | Path = "hpsl-out/experiments/recognition", seed: int = 0,
        echo: Printer = print) -> dict[str, Any]:
    """The recognition table over seeds ``seed .. seed + 3`` into the run folder ``out``
    (``quick``: seed ``seed`` only, 2 demonstrations per skill, 1 test; runs serially:
    ``workers`` and ``engine`` are noted, not used).
    Writes ``config.json``, ``table.md`` and ``run.json``.
    """
    from hpsl.experiments.report import RunFolder, markdown_table

    t0 = time.perf_counter()
    folder = RunFolder(out, "recognition", echo)
    params = dict(demos=2, tests=1, nu=10, lags=(25,), seeds=[seed]) if quick else \
        dict(demos=10, tests=10, nu=10, lags=(25, 50), seeds=[seed + k for k in range(4)])
    folder.write_config({"quick": quick, "seed": seed, "demos_per_skill": params["demos"],
                         "tests": params["tests"], "nu": params["nu"], "lags": list(params["lags"]),
                         "seeds": params["seeds"]})
    per_seed: dict[str, list[float]] = {}
    lags: dict[str, list[int]] = {}
    held: dict[str, list[int]] = {}
    per_run: dict[str, list[float]] = {}
    settings = {}
    for s in params["seeds"]:
        t1 = time.perf_counter()
        res = recognition_table(s, demos=params["demos"], tests=params["tests"], nu=params["nu"],
                                lags=params["lags"], echo=echo)
        settings[s] = res["settings"]
        for name, m in res["methods"].items():
            per_seed.setdefault(name, []).append(m["error"])
            lags.setdefault(name, []).extend(m["lags"])
            held.setdefault(name, []).extend(m["held_lags"])
            per_run.setdefault(name, []).extend(m["per_run"])
        echo(f"  seed {s}: {time.perf_counter() - t1:.1f} s; recognizer settings {res['settings']}; "
             f"segments {res['methods']['segments (online)']['error']:.3f}")
    best = best_of(per_seed)
    shown = [n for n in per_seed if n in best.values()]
    paper = {"PSLE": "0.217", "PSLH": "0.147"}
    rows = []
    for name in shown:
        errs = per_seed[name]
        lg = lags[name]
        rows.append([name] + [f"{e:.3f}" for e in errs] + [f"**{np.mean(errs):.3f}**" if name.startswith("segments (")
                                                           else f"{np.mean(errs):.3f}",
                                                           f"{min(errs):.3f}-{max(errs):.3f}",
                                                           f"{np.median(lg):.1f} / {max(lg)}",
                                                           _by_kind(lg), f"{np.median(held[name]):.1f}",
                                                           paper.get(name.split(" (")[0], "-")])
    header = ["method"] + [f"seed {s}" for s in params["seeds"]] + ["mean", "range", "lag median / max",
                                                                    "lag median L->C / C->U", f"lag held {HOLD}, median",
                                                                    "paper"]
    notes = [f"{params['tests']} whole-task test runs per seed, {params['demos']} demonstrations per skill; "
             f"PSLE/PSLH window nu = {params['nu']}; a uniform guess over three skills scores 0.444",
             "segments: the recognizer's settings chosen by leave-one-out on each seed's training "
             "demonstrations only: " + "; ".join(f"seed {s} {v}" for s, v in settings.items()),
             "online rows use events up to t; 'lag L' rows wait for event t + L (not online)",
             "lag: symbols from a true switch until the argmax names the new skill (median / max over all "
             "switches; for the lagged rows, add L for the delay in real time); by switch: Load -> Corridor and "
             f"Corridor -> Unload apart; held {HOLD}: until the argmax names the new skill and keeps it for "
             f"{HOLD} symbols (benchmarks/recognition_lag.py: where the lag comes from)",
             "peers (Markov-1 window, kNN window, HMM) are shown with the best of their settings on these "
             "tests: " + ", ".join(best[f] for f in ("Markov-1 window", "kNN window", "HMM") if f in best)]
    if not hmmlearn_available():
        notes.append("HMM peer skipped: hmmlearn is not installed (hpsl[peers])")
    folder.write_table("Paper V table I: recognition error" + (" (quick check, not a result)" if quick else ""),
                       markdown_table(header, rows), notes)
    folder.finish(workers=workers, engine=engine, wall_s=round(time.perf_counter() - t0, 3),
                  note="runs serially in this process")
    errors = {n.split(" (")[0] if n.startswith(("PSLE", "PSLH")) else n: float(np.mean(v)) for n, v in per_seed.items()}
    return {"errors": errors, "per_seed": per_seed, "per_run": per_run, "lags": lags, "held_lags": held, "best": best,
            "settings": settings, "folder": str(folder.path)}
