"""Compose a 2-layer stack, train it on two demonstrations, run it in a fake room, write run.rrd.

    PYTHONPATH=. python examples/two_layer.py        # then: rerun run.rrd
"""

from __future__ import annotations

import numpy as np
from _scripted import STARTS, demonstrations

from hpsl.layers import BayesianContextLayer, ObservationLayer
from hpsl.modules import default_modules
from hpsl.stack import Stack
from hpsl.viz import RerunSink
from hpsl.worlds import FakeWorld, room

stack = Stack([ObservationLayer(), BayesianContextLayer()], default_modules())
stack.train(demonstrations())

start = np.add(STARTS["wander"], (0.1, 0.1, 0.05))  # near, not at, where wandering was shown
result = stack.run(FakeWorld(room(), seed=3), ticks=400, seed=0, start=start, sinks=[RerunSink("run.rrd")])

dominant = result.dominant("context")
travelled = np.linalg.norm(np.diff(result.poses[:, :2], axis=0), axis=1).sum()
print(f"dispatch order: {' -> '.join(stack.wiring.order)}")
print(f"400 ticks: travelled {travelled:.1f} m, {result.bumps} bumps, mean trust {result.trust.mean():.2f}, "
      f"'wander' dominant on {dominant.count('wander') / len(dominant):.0%} of ticks")
print("wrote run.rrd (open it with: rerun run.rrd)")
