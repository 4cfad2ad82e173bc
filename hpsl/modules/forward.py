"""The forward module: the observation part of ``ê_{t+1}``, the expected next observation."""

from __future__ import annotations


import attrs
import numpy as np

from hpsl.bus import Input, Topic
from hpsl.layers.base import Inputs, LayerBase, Outputs, RunInfo
from hpsl.layers.messages import EventPrediction, ExpectedObservation
from hpsl.modules.inverse import ModuleState, action_size

__all__ = ["ForwardModule", "ForwardParams"]


@attrs.frozen
class ForwardParams:
    """Parameters of :class:`ForwardModule` (``n_action=None``: from the run's layout)."""

    n_action: int | None = None


class ForwardModule(LayerBase):
    """Publishes ``ŷ_{t+1}`` and, one tick later, how far the observation fell from it.

    The miss ``y_t - ŷ_t`` per sensor is what a user compares on the rerun timeline
    (e.g. expected against measured laser ranges).
    """

    default_name = "forward"
    params_type = ForwardParams
    spec_fields = ("prediction_topic",)

    def __init__(self, params: ForwardParams | None = None, *, name: str | None = None, period: int = 1,
                 prediction_topic: str = "observation/prediction"):
        super().__init__(params, name=name, period=period)
        self.prediction_topic = prediction_topic

    @property
    def inputs(self) -> tuple[Input, ...]:
        return (Input(Topic(self.prediction_topic, EventPrediction)),)

    @property
    def expected_topic(self) -> Topic:
        return Topic(f"{self.name}/expected", ExpectedObservation)

    @property
    def outputs(self) -> tuple[Topic, ...]:
        return (self.expected_topic,)

    def new_state(self, seed: int | None = None) -> ModuleState:
        return ModuleState(seed)

    def start(self, state: ModuleState, info: RunInfo) -> None:
        state.n_action = action_size(self.name, self.params.n_action, info)

    def step(self, state: ModuleState, tick: int, inputs: Inputs) -> Outputs:
        n = state.n_action if state.n_action is not None else self.params.n_action
        if n is None:
            raise ValueError(f"{self.name!r} was not started (no action size); run it inside a Stack")
        pred = inputs[self.prediction_topic]
        if pred is None:
            raise ValueError(f"{self.name!r}: no prediction on {self.prediction_topic!r} at tick {tick}")
        observed = np.asarray(pred.observed[n:], dtype=float)
        error = None if state.last is None else observed - state.last
        expected = None if pred.event is None else np.array(pred.event[n:], dtype=float)
        state.last = expected
        return {self.expected_topic.name: ExpectedObservation(tick=tick, source=self.name, expected=expected, error=error)}
