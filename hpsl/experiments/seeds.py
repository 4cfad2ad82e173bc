"""Tuning seeds and report seeds, kept apart by construction, and tables pooled over seeds.

A parameter may be chosen on a *tuning seed* only. A headline figure comes from the
*report seeds*: seeds no parameter was chosen on and no result was looked at before
the settings were frozen, run once per release. ``hpsl experiment NAME --seeds ...``
runs an experiment once per seed (each into ``OUT/seed-S``) and writes a pooled table
into ``OUT``: per-seed counts, the pooled rate with its 95 % Wilson interval, and the
role of every seed.

An experiment module says what pools by defining either or both of

- ``MEASURES``: ``{name: record -> bool}``, counted per ``record["case"]`` over the
  trial records its ``run`` returns (``result["records"]``);
- ``SCALARS``: ``{name: result -> float}``, one figure per seed, pooled as the mean
  with a 95 % Student-t interval over the seeds.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

__all__ = ["TUNING_SEEDS", "REPORT_SEEDS", "seed_role", "wilson", "t_interval", "parse_seeds", "run_seeds",
           "pooled_counts", "pooled_table"]

Printer = Callable[[str], None]

#: Seeds on which parameters were chosen or results were looked at while tuning (0-9:
#: every seed used by the work so far, 0, 1, 2, 5 and 7 among them). Nothing reported
#: as a headline figure may come from them.
TUNING_SEEDS: tuple[int, ...] = tuple(range(10))
#: Seeds chosen once, before any run on them, for headline figures. No parameter is
#: chosen on them; a release runs them once, after its settings are frozen.
REPORT_SEEDS: tuple[int, ...] = (2031, 4057, 6173)

#: Two-sided 95 % quantiles of Student's t for 1..30 degrees of freedom (then the normal's).
_T95 = (12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160, 2.145,
        2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048,
        2.045, 2.042)


def seed_role(seed: int) -> str:
    """``"tuning"``, ``"report"`` or ``"other"`` (a seed in neither list)."""
    if seed in TUNING_SEEDS:
        return "tuning"
    if seed in REPORT_SEEDS:
        return "report"
    return "other"


def wilson(k: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """The Wilson score interval of ``k`` successes in ``n`` trials (95 % by default)."""
    if isinstance(k, bool) or isinstance(n, bool) or not (0 <= k <= n) or n < 1:
        raise ValueError(f"need 0 <= k <= n and n >= 1, got k={k!r}, n={n!r}")
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


def t_interval(values: Sequence[float]) -> tuple[float, float, float]:
    """(mean, low, high): the mean of ``values`` with its 95 % Student-t interval
    (low = high = mean for a single value, which has no spread to estimate)."""
    xs = [float(v) for v in values]
    if not xs:
        raise ValueError("t_interval needs at least one value")
    mean = sum(xs) / len(xs)
    if len(xs) == 1:
        return mean, mean, mean
    sd = math.sqrt(sum((x - mean) ** 2 for x in xs) / (len(xs) - 1))
    t = _T95[len(xs) - 2] if len(xs) - 1 <= len(_T95) else 1.959964
    half = t * sd / math.sqrt(len(xs))
    return mean, mean - half, mean + half


def parse_seeds(values: Sequence[str]) -> list[int]:
    """``--seeds`` values: non-negative ints, or ``report`` / ``tuning`` for those lists; no repeats."""
    out: list[int] = []
    for v in values:
        if v == "report":
            out.extend(REPORT_SEEDS)
        elif v == "tuning":
            out.extend(TUNING_SEEDS)
        else:
            try:
                s = int(v)
            except ValueError:
                raise ValueError(f"a seed is a non-negative int, 'report' or 'tuning', got {v!r}") from None
            if s < 0:
                raise ValueError(f"a seed is a non-negative int, got {v!r}")
            out.append(s)
    if not out:
        raise ValueError("--seeds needs at least one seed")
    if len(set(out)) != len(out):
        raise ValueError(f"--seeds names a seed twice: {out}")
    return out


def pooled_counts(records_by_seed: Mapping[int, Sequence[Mapping[str, Any]]],
                  measures: Mapping[str, Callable[[Mapping[str, Any]], bool]]) -> list[dict[str, Any]]:
    """One row per (case, measure): the count and runs of each seed, pooled, with the Wilson interval."""
    cases: list[str] = []
    for records in records_by_seed.values():
        for r in records:
            if r["case"] not in cases:
                cases.append(r["case"])
    rows = []
    for case in cases:
        for name, measure in measures.items():
            per_seed = {}
            for seed, records in records_by_seed.items():
                rs = [r for r in records if r["case"] == case]
                per_seed[seed] = (sum(bool(measure(r)) for r in rs), len(rs))
            k = sum(c for c, _ in per_seed.values())
            n = sum(m for _, m in per_seed.values())
            lo, hi = wilson(k, n) if n else (float("nan"), float("nan"))
            rows.append({"case": case, "measure": name, "per_seed": per_seed, "k": k, "n": n,
                         "rate": k / n if n else float("nan"), "low": lo, "high": hi})
    return rows


def _role_note(seeds: Sequence[int]) -> str:
    roles = {s: seed_role(s) for s in seeds}
    text = ", ".join(f"{s} ({roles[s]})" for s in seeds)
    if any(r == "tuning" for r in roles.values()):
        text += "; a tuning seed is where parameters were chosen: its figures are not a result"
    return f"seeds: {text}"


def pooled_table(count_rows: Sequence[Mapping[str, Any]], scalar_rows: Sequence[Mapping[str, Any]],
                 seeds: Sequence[int]) -> tuple[str, list[str]]:
    """The markdown of the pooled tables and their notes."""
    from hpsl.experiments.report import markdown_table

    parts = []
    if count_rows:
        header = ["case", "measure", *[f"seed {s} ({seed_role(s)})" for s in seeds], "pooled", "95 % interval"]
        body = [[r["case"], r["measure"], *[f"{r['per_seed'][s][0]}/{r['per_seed'][s][1]}" for s in seeds],
                 f"{r['k']}/{r['n']} ({r['rate']:.0%})", f"{r['low']:.0%}-{r['high']:.0%}"] for r in count_rows]
        parts.append(markdown_table(header, body))
    if scalar_rows:
        header = ["figure", *[f"seed {s} ({seed_role(s)})" for s in seeds], "mean", "95 % interval"]
        body = [[r["name"], *[f"{r['per_seed'][s]:.3f}" for s in seeds], f"{r['mean']:.3f}",
                 f"{r['low']:.3f}-{r['high']:.3f}"] for r in scalar_rows]
        parts.append(markdown_table(header, body))
    notes = [_role_note(seeds),
             "pooled: every run of every seed; interval: Wilson score (counts), Student t over the seeds (figures)"]
    return "\n\n".join(parts), notes


def run_seeds(name: str, seeds: Sequence[int], *, out: Path, echo: Printer = print,
              **options: Any) -> dict[str, Any]:
    """Run experiment ``name`` once per seed into ``out/seed-S`` and pool what it defines."""
    import json

    from hpsl.experiments import experiment, run_experiment
    from hpsl.experiments.report import RunFolder, _atomic_write

    module = experiment(name)
    measures = getattr(module, "MEASURES", {})
    scalars = getattr(module, "SCALARS", {})
    out = Path(out)
    echo(f"{name}: {len(seeds)} seeds, one run folder each under {out}; " + _role_note(seeds))
    results: dict[int, dict[str, Any]] = {}
    for i, seed in enumerate(seeds):
        echo(f"--- seed {seed} ({seed_role(seed)}), {i + 1} of {len(seeds)}")
        results[seed] = run_experiment(name, out=out / f"seed-{seed}", seed=seed, echo=echo, **options)
    count_rows = pooled_counts({s: r["records"] for s, r in results.items()}, measures) if measures else []
    scalar_rows = []
    for fig, fn in scalars.items():
        per_seed = {s: float(fn(r)) for s, r in results.items()}
        mean, lo, hi = t_interval(list(per_seed.values()))
        scalar_rows.append({"name": fig, "per_seed": per_seed, "mean": mean, "low": lo, "high": hi})
    folder = RunFolder(out, name, echo)
    folder.write_config({"seeds": list(seeds), "roles": {str(s): seed_role(s) for s in seeds},
                         "options": {k: v for k, v in options.items() if k != "workers"},
                         "folders": {str(s): f"seed-{s}" for s in seeds}})
    table, notes = pooled_table(count_rows, scalar_rows, seeds)
    if table:
        folder.write_table(f"{name}: pooled over {len(seeds)} seeds" + (" (quick check, not a result)"
                                                                       if options.get("quick") else ""),
                           table, notes)
    else:
        echo(f"  {name} defines no pooled figures; each seed's table is in its folder")
    plain = {"seeds": list(seeds), "roles": {str(s): seed_role(s) for s in seeds},
             "counts": [{**r, "per_seed": {str(s): list(v) for s, v in r["per_seed"].items()}} for r in count_rows],
             "figures": [{**r, "per_seed": {str(s): v for s, v in r["per_seed"].items()}} for r in scalar_rows],
             "folders": {str(s): f"seed-{s}" for s in seeds}}
    _atomic_write(out / "pooled.json", json.dumps(plain, indent=1, sort_keys=True) + "\n")
    return {"seeds": list(seeds), "counts": count_rows, "figures": scalar_rows, "per_seed": results,
            "folder": str(out)}
