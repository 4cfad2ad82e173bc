"""The reactive fallback keeps a disc robot off the furniture and out of corners."""

import numpy as np
import pytest

from hpsl.layers.base import RunInfo
from hpsl.layers.messages import RobotEvent
from hpsl.modules.fallback import ReactiveFallback
from hpsl.worlds import FakeWorld
from hpsl.worlds.builtin import apartment


@pytest.mark.parametrize("start", ["3", "4"])
def test_fallback_alone_drives_without_bumps_or_getting_stuck(start):
    # before the swept-corridor check it pushed into furniture from 4 (496 bumps in 600
    # ticks) and rocked on the spot in the bedroom corner from 3 (1.4 m in 2000 ticks)
    env = FakeWorld(apartment(), seed=3)
    event = env.reset(start=start)
    fallback = ReactiveFallback()
    state = fallback.new_state(0)
    fallback.start(state, RunInfo(layout=env.layout, dt=env.dt, laser_angles=env.laser_angles,
                                  wiring_dot=""))
    bumps, travelled, last = 0, 0.0, env.pose[:2].copy()
    for t in range(1200):
        msg = RobotEvent(tick=t, source="robot", event=event, time=env.time)
        command = fallback.step(state, t, {"robot/event": msg})["fallback/command"].command
        event = env.step(command)
        bumps += env.bumped
        travelled += float(np.linalg.norm(env.pose[:2] - last))
        last = env.pose[:2].copy()
    assert bumps == 0
    assert travelled > 8.0  # measured: 20.4 m from 3, 28.7 m from 4 in 2000 ticks
