"""A 3-layer stack recognises a behavior switch; the top layer predicts the next context.

Layer 1 predicts events, layer 2 (Bayesian) infers which behavior is on, layer 3 (a
discrete PSL over layer 2's dominant contexts, every 10 ticks) learned that "circle"
follows "wander" and keeps that context alive in layer 2. The run is replayed from
a recording in which the driver switches at tick 150.

    PYTHONPATH=. python examples/three_layer.py      # then: rerun switch.rrd
"""

from __future__ import annotations

from pathlib import Path

from _scripted import demonstrations, switching_run

from hpsl.layers import BayesianContextLayer, ObservationLayer, PSLContextLayer
from hpsl.stack import Replay, Stack
from hpsl.viz import RerunSink
from hpsl.worlds import FakeWorld, room

demos = demonstrations(order=("wander", "circle", "wander", "circle"))
events, truth = switching_run()
layout = FakeWorld(room()).layout

for top in (None, PSLContextLayer(period=10)):
    layers = [ObservationLayer(), BayesianContextLayer()] + ([top] if top else [])
    stack = Stack(layers).train(demos)
    sinks = [RerunSink("switch.rrd")] if top else []
    result = stack.run(Replay(events, layout=layout, dt=0.05), len(events), sinks=sinks)
    dominant = result.dominant("context")
    right = sum(d == t for d, t in zip(dominant, truth)) / len(truth)
    switch = next(t for t in range(150, len(dominant)) if set(dominant[t:]) == {"circle"})
    print(f"{len(layers)} layers: right context on {right:.0%} of ticks, 'circle' recognised {switch - 150} ticks "
          f"after the switch")
Path("stack.dot").write_text(stack.to_dot())
print("wrote switch.rrd and stack.dot (dot -Tpng stack.dot -o stack.png)")
