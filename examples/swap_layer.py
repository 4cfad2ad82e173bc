"""The same run with one layer swapped: the PSL context layer in place of the Bayesian one.

    PYTHONPATH=. python examples/swap_layer.py       # then: rerun run_swapped.rrd
"""

from __future__ import annotations

import numpy as np
from _scripted import STARTS, demonstrations

from hpsl.layers import BayesianContextLayer, ObservationLayer, PSLContextLayer
from hpsl.modules import default_modules
from hpsl.stack import Stack
from hpsl.viz import RerunSink
from hpsl.worlds import FakeWorld, room

bayesian = Stack([ObservationLayer(), BayesianContextLayer()], default_modules())
swapped = bayesian.replace("context", PSLContextLayer())     # the one line that swaps

demos = demonstrations(order=("wander", "circle", "wander", "circle"))
start = np.add(STARTS["circle"], (0.05, 0.1, 0.0))
for name, stack, path in (("bayesian", bayesian, "run_bayesian.rrd"), ("psl-context", swapped, "run_swapped.rrd")):
    result = stack.train(demos).run(FakeWorld(room(), seed=3), ticks=300, seed=0, start=start,
                                    sinks=[RerunSink(path)])
    layer = stack.layers[1].name
    share = result.dominant(layer).count("circle") / 300
    print(f"{name:12s}: 'circle' dominant on {share:.0%} of ticks, mean trust {result.trust.mean():.2f}, "
          f"{result.bumps} bumps -> {path}")
