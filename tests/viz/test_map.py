"""A run on a robot in a described world draws the world's map in the recording."""

import numpy as np
import pytest

from hpsl.layers import BayesianContextLayer, ObservationLayer
from hpsl.modules import default_modules
from hpsl.stack import Stack
from hpsl.testing import record_demonstration
from hpsl.worlds import FakeWorld
from hpsl.worlds.builtin import apartment


def test_rrd_holds_the_walls_furniture_and_named_areas(tmp_path):
    pytest.importorskip("rerun")
    from hpsl.viz import RerunSink
    from hpsl.viz.rrd import read_recording

    world = apartment()
    env = FakeWorld(world, seed=0)
    stack = Stack([ObservationLayer(), BayesianContextLayer()], default_modules())
    stack.train([record_demonstration(env, lambda event, t: np.array([0.2, 0.1]), 40, "arc", start="4")])
    path = tmp_path / "map.rrd"
    stack.run(FakeWorld(world, seed=1), ticks=20, start="4", sinks=[RerunSink(path)])
    rec = read_recording(path)
    ((tick, outlines),) = rec.strips("world/map/boxes")
    assert tick == -1 and len(outlines) == len(world.boxes)  # static, one outline per box
    first = world.boxes[0]
    np.testing.assert_allclose(outlines[0][:4].mean(axis=0), first.center, atol=1e-9)
    assert "/world/map/areas" in rec.entities
