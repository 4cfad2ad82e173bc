"""ObservationParams.condense: the observation layer condenses its library after training."""

from __future__ import annotations

import numpy as np
import pytest

from hpsl.bus import Topic
from hpsl.layers import ObservationLayer, ObservationParams, RobotEvent
from hpsl.robots import EventLayout
from hpsl.testing import ScriptedDemonstration

LAYOUT = EventLayout(names=("v", "w", "a", "b", "c", "d"), units=("m/s", "rad/s", "m", "m", "m", "m"),
                     n_action=2, eps=(0.1, 0.1, 0.8, 0.8, 0.8, 0.8))


def demos(n: int = 6) -> list[ScriptedDemonstration]:
    """A noisy drive along a curve that slows down and stops at its end, n times."""
    rng = np.random.default_rng(5)
    out = []
    for _ in range(n):
        t = np.linspace(0.0, 3.0, 50)
        sensors = np.stack([np.sin(t + k) * 2.0 for k in range(4)], axis=1) + rng.normal(0, 0.05, (50, 4))
        actions = np.stack([np.clip(0.4 - 0.4 * np.maximum(t - 2.2, 0), 0, None), 0.2 * np.cos(t)], axis=1).round(2)
        actions[-1] = 0.0
        out.append(ScriptedDemonstration("drive", np.hstack([actions, sensors]), LAYOUT, 20.0))
    return out


def trained(**params):
    obs = ObservationLayer(ObservationParams.controller(**params)).connect(Topic("robot/event", RobotEvent), None)
    state = obs.new_state()
    obs.train(state, demos())
    return state.backend.psl


def test_condense_keeps_a_smaller_library_with_every_stop():
    full = trained()
    small = trained(condense=0.8)
    assert len(small) < 0.5 * len(full)
    stops = lambda psl: sum(bool(np.all(np.asarray(h.head)[:2] == 0.0)) for h in psl.hypotheses)
    assert stops(full) > 0 and stops(small) == stops(full)  # what ends a behavior stays
    # the action dimensions are strict: a tolerance of 0 cone widths keeps more than 2
    assert len(trained(condense=0.8, condense_tolerance=0.0)) > len(small)


def test_condense_is_saved_with_the_layer_and_checked():
    assert ObservationParams.controller(condense=0.8).condense == 0.8
    with pytest.raises(ValueError, match="condense"):
        ObservationParams.controller(condense=0.0)
    with pytest.raises(ValueError, match="strategy='contexts'"):
        ObservationParams.controller(condense=0.8, strategy="paper7")
    with pytest.raises(ValueError, match="learner='fuzzy'"):
        ObservationParams(learner="discrete", eps=0.3, strategy="contexts", condense=0.8)
    with pytest.raises(ValueError, match="condense_tolerance"):
        ObservationParams.controller(condense=0.8, condense_tolerance=-1.0)
