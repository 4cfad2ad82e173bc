"""How much a rerun recording costs: the default 2-layer stack on the fake world, run with
and without the rerun sink (writing an .rrd), best of a few repeats.

    PYTHONPATH=. python benchmarks/bench_logging.py [--ticks 2000] [--repeats 3]

Prints, measured in the same process:

* the one-time cost of the first ``RerunSink`` (importing rerun, starting its runtime,
  opening the file and sending the blueprint), paid once per process;
* per case the seconds of creating the sinks *and* running (best of the repeats; later
  sinks cost milliseconds to create) and the ratio against the run without sink;
* the ratio of a one-shot run (first sink + run), which is what a user's single
  ``stack.run(..., sinks=[RerunSink(...)])`` pays.

``flush_every=50`` is the live-viewer default; ``flush_every=1`` (a send_columns call per
entity per tick) shows what the batching saves.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from hpsl.bus import MessageRecorder
from hpsl.layers import BayesianContextLayer, ObservationLayer
from hpsl.modules import default_modules
from hpsl.stack import Stack
from hpsl.testing import record_demonstration
from hpsl.viz import RerunSink
from hpsl.worlds import FakeWorld, room


def wander(event, tick):
    return np.array([0.3, 0.8 if event[10:14].min() < 1.2 else 0.0])


def spin(event, tick):
    return np.array([0.0, 0.8])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    demos = [record_demonstration(FakeWorld(room(), seed=1), wander, 400, "wander", seed=1, start=(1.5, 2.0, 0.0)),
             record_demonstration(FakeWorld(room(), seed=2), spin, 150, "spin", seed=2, start=(4.5, 1.5, 1.5))]
    stack = Stack([ObservationLayer(), BayesianContextLayer()], default_modules()).train(demos)
    tmp = Path(tempfile.mkdtemp(prefix="hpsl-bench-"))

    def run(sinks) -> None:
        stack.run(FakeWorld(room(), seed=5), args.ticks, seed=0, start=(1.6, 2.1, 0.1), sinks=sinks)

    # The first sink of a process pays for importing rerun and starting its runtime: a
    # one-shot user run pays it too, so it is timed before anything else touches rerun.
    t0 = time.perf_counter()
    first = RerunSink(tmp / "first.rrd", recording_id="first")
    first_cost = time.perf_counter() - t0
    first.close()
    run([])  # warm-up, not timed

    def timed(make_sinks) -> float:
        best = float("inf")
        for i in range(args.repeats):
            t0 = time.perf_counter()
            run(make_sinks(i))  # creating the sinks is part of what logging costs
            best = min(best, time.perf_counter() - t0)
        return best

    cases = [
        ("no sink", lambda i: []),
        ("in-memory recorder", lambda i: [MessageRecorder()]),
        ("rerun .rrd (default, 1000)", lambda i: [RerunSink(tmp / f"batched{i}.rrd", recording_id="b")]),
        ("rerun .rrd, flush_every=50", lambda i: [RerunSink(tmp / f"live{i}.rrd", recording_id="l", flush_every=50)]),
        ("rerun .rrd, flush_every=1", lambda i: [RerunSink(tmp / f"rowwise{i}.rrd", recording_id="r", flush_every=1)]),
    ]
    print(f"default 2-layer stack + 4 modules on FakeWorld(room), {args.ticks} ticks, "
          f"library {len(stack.state('observation').backend)} hypotheses, best of {args.repeats}, "
          "each time includes creating the case's sinks")
    print(f"  first RerunSink() in this process: {first_cost:.3f} s (once per process)")
    base = None
    seconds_of = {}
    for name, make in cases:
        seconds = seconds_of[name] = timed(make)
        base = base or seconds
        print(f"  {name:30s} {seconds:7.3f} s  {1e3 * seconds / args.ticks:6.3f} ms/tick  ratio {seconds / base:5.2f}")
    one_shot = first_cost + seconds_of["rerun .rrd (default, 1000)"]
    print(f"  one-shot run with .rrd (first sink + run): {one_shot:.3f} s  ratio {one_shot / base:5.2f}")
    for name in ("batched0", "live0"):
        print(f"  .rrd size ({name[:-1]}): {(tmp / f'{name}.rrd').stat().st_size / 1e6:.2f} MB")


if __name__ == "__main__":
    main()
