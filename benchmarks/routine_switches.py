"""How soon the stacks of ``hpsl experiment routine`` recognize each switch of behavior in a routine.

For each run folder written by ``hpsl experiment routine`` (one seed each; give the
``seed-S`` folders of a ``--seeds`` run), the teacher demonstrates each routine again
(``--demos`` fresh demonstrations, seeded apart from the folder's own, so none of them
was learned from), and each is replayed (no control) through

- ``depth 2``: the folder's two-layer stack;
- ``depth 3``: the folder's trained depth-3 stack with its order layer *not* told the
  routine (``OrderParams(clamp=None)``, via :meth:`hpsl.stack.Stack.reconfigured`): it
  recognizes the routine from the behaviors seen and expects the next one;
- ``depth 3, told``: the same stack clamped to the routine being shown.

Per switch of the teacher's step label it measures the lag: seconds from the switch
until the context layer's dominant behavior is the new one (for good: the first tick
from which it stays so for one second, or to the end of the behavior); it prints the
median lag, the share of switches recognized within 1 s, and the recognition error of
the context layer over the whole demonstration.

    python benchmarks/routine_switches.py hpsl-out/report/routine/seed-2031 [...] [--demos 3]
"""

from __future__ import annotations

import argparse
import json
import platform
from pathlib import Path

import numpy as np


def _switches(labels: list[str]) -> list[tuple[int, str, int]]:
    """(tick, new behavior, ticks it lasts) for each change of the step label."""
    out = []
    for t in range(1, len(labels)):
        if labels[t] != labels[t - 1]:
            end = next((u for u in range(t + 1, len(labels)) if labels[u] != labels[t]), len(labels))
            out.append((t, labels[t], end - t))
    return out


def _lag(dominant: list[str], tick: int, behavior: str, length: int, hold: int) -> int | None:
    """Ticks from ``tick`` until ``behavior`` is dominant and stays so for ``hold`` ticks (or to the
    end of its stretch); ``None`` when that never happens within the stretch."""
    end = tick + length
    for t in range(tick, end):
        stay = min(t + hold, end)
        if all(d == behavior for d in dominant[t:stay]):
            return t - tick
    return None


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", nargs="+", type=Path)
    ap.add_argument("--demos", type=int, default=3, help="fresh demonstrations of each routine per folder")
    args = ap.parse_args(argv)

    from hpsl.experiments.routine import ROUTINES
    from hpsl.experiments.trials import make_world
    from hpsl.layers import OrderLayer, OrderParams
    from hpsl.psl import recognition_error, template
    from hpsl.stack import Replay, Stack
    from hpsl.teacher import Teacher, apartment_routines
    from hpsl.worlds.builtin import apartment

    print(f"python {platform.python_version()}, {platform.machine()}, {platform.processor() or 'cpu'}")
    rows: dict[str, dict[str, list]] = {}
    for folder in args.folders:
        config = json.loads((folder / "config.json").read_text())["parameters"]
        seed, sim = int(config["seed"]), config["sim"]
        two = Stack.load(folder / "stacks" / "depth2.npz")
        three = Stack.load(folder / "stacks" / "depth3-breakfast.npz")
        stacks = {"depth 2": lambda routine: two,
                  "depth 3": lambda routine: three.reconfigured("order", OrderLayer(OrderParams(clamp=None))),
                  "depth 3, told": lambda routine: three.reconfigured("order", OrderLayer(OrderParams(clamp=routine)))}
        teacher = Teacher(make_world(sim, apartment(), seed), seed=seed + 7919)
        for routine in ROUTINES:
            demos = teacher.demonstrations(apartment_routines()[routine], n=args.demos)
            for demo in demos:
                labels = list(demo.step_labels)
                hold = int(round(demo.rate))  # one second
                for name, make in stacks.items():
                    stack = make(routine)
                    res = stack.run(Replay(demo.events, layout=demo.layout, dt=1.0 / demo.rate), len(demo.events),
                                    seed=seed)
                    dominant = list(res.dominant("context"))
                    row = rows.setdefault(name, {"lags": [], "missed": 0, "errors": []})
                    for tick, behavior, length in _switches(labels):
                        lag = _lag(dominant, tick, behavior, length, hold)
                        if lag is None:
                            row["missed"] += 1
                        else:
                            row["lags"].append(lag / demo.rate)
                    contexts = list(res.contexts["context"])
                    row["errors"].append(recognition_error(np.asarray(res.responsibility["context"]),
                                                           template(labels, contexts)))
        print(f"{folder}: seed {seed}, {sim}, {args.demos} fresh demonstrations of each routine")
    print(f"{'stack':<15} {'switches':>8} {'median lag (s)':>15} {'within 1 s':>11} {'never':>6} "
          f"{'recognition error':>18}")
    for name, row in rows.items():
        n = len(row["lags"]) + row["missed"]
        within = sum(lag <= 1.0 for lag in row["lags"])
        median = float(np.median(row["lags"])) if row["lags"] else float("nan")
        print(f"{name:<15} {n:>8} {median:>15.2f} {within:>5}/{n:<5} {row['missed']:>6} "
              f"{float(np.mean(row['errors'])):>18.3f}")


if __name__ == "__main__":
    main()
