"""Paper IV's Case 3 (PSL vs first-order Markov vs S-Learning on a sine) and a small fuzzy recognition example.

:func:`sine_job` is ``hpsl sine``; ``hpsl experiment sine`` runs it into a run folder
with the Case 3 curves as ``case3.rrd`` (``--quick``: 50 s of sine instead of 200).
S-Learning is :class:`hpsl.psl.slearning.SLearning`, once without a maximum sequence
length and once with ``m = 10`` (Paper IV does not give the ``m`` it used).
Paper IV reports Case 3 as a figure only (figure 3), so the table sets its claims in
words beside the measured numbers.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

__all__ = ["sine_job", "run", "SUMMARY"]

SUMMARY = "Paper IV Case 3: PSL vs first-order Markov vs S-Learning on a quantized sine, and fuzzy recognition"

#: Paper IV section 4.2 on Case 3 (its figure 3 has no printed numbers)
PAPER = {"PSL": "fewest accumulated errors; library stops growing",
         "Markov-1": "reference only: cannot learn the pattern",
         "S-Learning": "predicts almost perfectly; library significantly larger than PSL's, keeps growing"}
Printer = Callable[[str], None]


def _plot_case3(path: Path, curves: dict[str, Any]) -> None:
    """Accumulated errors and library size per step (Paper IV figure 3) as a rerun recording."""
    from hpsl.errors import require

    rr = require("rerun", "rerun-sdk", "writing the Case 3 curves")
    rec = rr.RecordingStream("hpsl-sine", recording_id="hpsl-sine")
    rec.save(str(path))
    for label, trace in curves.items():
        name = label.replace(" m=", "-m").replace(" ", "-")  # entity paths take no spaces
        steps = rr.TimeColumn("tick", sequence=np.arange(len(trace)))
        rec.send_columns(f"accumulated_errors/{name}", indexes=[steps],
                         columns=rr.Scalars.columns(scalars=trace.accumulated_errors.astype(float)))
        rec.send_columns(f"library_size/{name}", indexes=[steps],
                         columns=rr.Scalars.columns(scalars=trace.library_size.astype(float)))
    rec.flush()


def sine_job(*, duration: float = 200.0, noise: float = 0.05, sigma2: float = 0.5, seed: int = 0,
             rrd: str | Path | None = None, echo: Printer = print) -> dict[str, Any]:
    """Paper IV's Case 3 (PSL vs first-order Markov vs S-Learning), then fuzzy PSL recognizing three patterns.

    With ``rrd`` the accumulated-error and library-size curves go to a rerun recording.
    """
    from hpsl.layers import dominant_context
    from hpsl.psl import DiscretePSL, FuzzyPSL, bayesian_responsibilities, recognition_error, template
    from hpsl.psl.markov import MarkovPredictor
    from hpsl.psl.sequences import quantized_sine
    from hpsl.psl.slearning import SLearning

    seq = quantized_sine(duration=duration)
    n = len(seq)
    echo(f"Case 3 (Paper IV): 0.1 Hz sine, {duration:g} s at 20 Hz, 20 levels -> {n} symbols")
    echo("online predict-then-learn, one pass:")
    rows, curves = [], {}
    learners = (("PSL", DiscretePSL()), ("Markov-1", MarkovPredictor()),
                ("S-Learning", SLearning()), ("S-Learning m=10", SLearning(max_length=10)))
    for name, learner in learners:
        t0 = time.perf_counter()
        trace = curves[name] = learner.learn(seq)
        dt = time.perf_counter() - t0
        quarter = len(trace) // 4
        last = trace.errors[-quarter:]
        grown = int(trace.library_size[-1] - trace.library_size[-quarter - 1])
        rows.append((name, int(trace.accumulated_errors[-1]), 1 - float(last.mean()), len(learner), grown,
                     (n - 1) / dt))
    echo(f"  {'model':15s} {'errors':>7s} {'last-quarter acc':>17s} {'library':>8s} {'grown in last quarter':>22s} "
         f"{'events/s':>10s}")
    for name, errs, acc, size, grown, rate in rows:
        echo(f"  {name:15s} {errs:7d} {acc:17.3f} {size:8d} {grown:22d} {rate:10.0f}")
    if rrd is not None:
        _plot_case3(Path(rrd), curves)
        echo(f"  curves written to {rrd} (open with: rerun {rrd})")

    echo("\nfuzzy PSL with three contexts, Bayesian recognition of a switching stream:")
    patterns = {"rising": [0, 1, 2, 3], "falling": [3, 2, 1, 0], "zigzag": [0, 2, 1, 3]}
    rng = np.random.default_rng(seed)

    def stream(name: str, length: int) -> np.ndarray:
        p = patterns[name]
        clean = np.array([[p[i % 4]] for i in range(length)], dtype=float)
        return clean + rng.normal(0.0, noise, size=clean.shape)

    psl = FuzzyPSL(0.5, alpha_hat=0.8)
    for name in patterns:
        psl.learn(stream(name, 80), context=name)
    segments = ["rising", "zigzag", "falling", "rising"]
    events = np.vstack([stream(s, 60) for s in segments])
    labels = [s for s in segments for _ in range(60)]
    lam = bayesian_responsibilities(psl, events, sigma2=sigma2)
    # a tie (the uniform start) is undecided, not the first context (hpsl.layers.dominant_context)
    dominant = np.array([dominant_context(psl.contexts, row) for row in lam])
    truth = template(labels, psl.contexts)
    err = recognition_error(lam, truth)
    echo(f"  library {len(psl)} hypotheses; contexts {', '.join(psl.contexts)}")
    for i, s in enumerate(segments):
        seg = dominant[i * 60:(i + 1) * 60]
        hit = np.flatnonzero(seg == s)
        when = f"recognized after {hit[0]} ticks" if hit.size else "not recognized"
        echo(f"  segment {i + 1} ({s:7s}): {when}, right on {np.mean(seg == s):.0%} of ticks")
    echo(f"  recognition error {err:.3f} (uniform guess: "
         f"{recognition_error(np.ones_like(lam), truth):.3f})")
    return {"errors": {r[0]: r[1] for r in rows}, "last_quarter": {r[0]: r[2] for r in rows},
            "library": {r[0]: r[3] for r in rows}, "grown_last_quarter": {r[0]: r[4] for r in rows},
            "recognition_error": err}


def run(*, quick: bool = False, workers: int | None = None, engine: str = "process",
        out: str | Path = "hpsl-out/experiments/sine", seed: int = 0,
        echo: Printer = print) -> dict[str, Any]:
    """The sine job into the run folder ``out`` (serial: ``workers`` and ``engine`` are
    noted, not used).
    Writes ``config.json``, ``table.md`` and ``run.json`` into the run folder ``out``.
    """
    from hpsl.experiments.report import RunFolder, markdown_table

    t0 = time.perf_counter()
    folder = RunFolder(out, "sine", echo)
    params = dict(duration=50.0 if quick else 200.0, noise=0.05, sigma2=0.5)
    rrd = None
    try:
        import rerun  # noqa: F401
        rrd = folder.file("case3.rrd")
    except ImportError:
        echo("curves not recorded: rerun-sdk is not installed")
    result = sine_job(seed=seed, rrd=rrd, echo=echo, **params)
    folder.write_config({"quick": quick, "seed": seed, **params})
    rows = [[m, e, f"{result['last_quarter'][m]:.3f}", result["library"][m], result["grown_last_quarter"][m],
             PAPER[m.split(" m=")[0]]] for m, e in result["errors"].items()]
    folder.write_table("Paper IV Case 3: accumulated prediction errors and library size" + (" (quick)" if quick else ""),
                       markdown_table(["model", "errors", "last-quarter accuracy", "library", "grown in last quarter",
                                       "Paper IV (figure 3, in words)"], rows),
                       [f"{params['duration']:g} s of a 0.1 Hz sine at 20 Hz, 20 levels; one online predict-then-learn "
                        "pass; library: hypotheses (PSL), edges (Markov-1), sequences (S-Learning)",
                        "S-Learning: hpsl.psl.slearning (what the papers leave open is guessed there); m: its "
                        "maximum sequence length",
                        f"fuzzy recognition error {result['recognition_error']:.3f}"])
    folder.finish(workers=workers, engine=engine, wall_s=round(time.perf_counter() - t0, 3),
                  note="runs serially in this process")
    return {**result, "folder": str(folder.path)}
