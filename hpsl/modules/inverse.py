"""The PSL inverse module: the action part of ``ê_{t+1} = (u_t, y_{t+1})`` is the command ``u_t``."""

from __future__ import annotations

from typing import Any

import attrs
import numpy as np

from hpsl.bus import Input, Topic
from hpsl.layers.base import Inputs, LayerState, Outputs, RunInfo
from hpsl.layers.messages import EventPrediction
from hpsl.modules.base import CommandModule

__all__ = ["InverseParams", "ModuleState", "PSLInverse", "action_size"]


def _optional_limits(value: Any) -> tuple[float, ...] | None:
    return None if value is None else tuple(float(v) for v in np.atleast_1d(value))


@attrs.frozen
class InverseParams:
    """Parameters of :class:`PSLInverse`.

    Attributes
    ----------
    n_action
        Size of the action block; ``None`` takes ``layout.n_action`` from the run.
    limits
        Symmetric command limits per action dimension (scalar or (n_action,)); ``None``: no clipping.
    """

    n_action: int | None = None
    limits: tuple[float, ...] | None = attrs.field(default=None, converter=_optional_limits)


class ModuleState(LayerState):
    """Running state of a module: the action size found at start and the last output."""

    def __init__(self, seed: int | None = None):
        super().__init__(seed)
        self.n_action: int | None = None
        self._clear_running()

    def _clear_running(self) -> None:
        self.last: np.ndarray | None = None

    def _snapshot(self) -> dict[str, Any]:
        return {"n_action": self.n_action, "last": None if self.last is None else self.last.copy()}


def action_size(name: str, configured: int | None, info: RunInfo) -> int:
    """The action block size: ``configured`` or the run's ``layout.n_action``; a clear error otherwise."""
    n = configured if configured is not None else getattr(info.layout, "n_action", None)
    if not isinstance(n, int) or n < 1:
        raise ValueError(f"{name!r} needs the number of action dimensions: give n_action or run on a source with a layout")
    return n


class PSLInverse(CommandModule):
    """Inverse model from the observation layer's prediction (SPEC section 5).

    With no prediction the command is zero with trust 0, leaving the decision to
    the arbiter (and the fallback).
    """

    default_name = "inverse"
    params_type = InverseParams
    spec_fields = ("prediction_topic",)

    def __init__(self, params: InverseParams | None = None, *, name: str | None = None, period: int = 1,
                 prediction_topic: str = "observation/prediction"):
        super().__init__(params, name=name, period=period)
        self.prediction_topic = prediction_topic

    @property
    def inputs(self) -> tuple[Input, ...]:
        return (Input(Topic(self.prediction_topic, EventPrediction)),)

    def new_state(self, seed: int | None = None) -> ModuleState:
        return ModuleState(seed)

    def start(self, state: ModuleState, info: RunInfo) -> None:
        state.n_action = action_size(self.name, self.params.n_action, info)

    def step(self, state: ModuleState, tick: int, inputs: Inputs) -> Outputs:
        n = state.n_action if state.n_action is not None else self.params.n_action
        if n is None:
            raise ValueError(f"{self.name!r} was not started (no action size); run it inside a Stack")
        pred = inputs[self.prediction_topic]
        if pred is None or pred.event is None:
            command, trust = np.zeros(n), 0.0
        else:
            if len(pred.event) < n:
                raise ValueError(f"{self.name!r}: the prediction has {len(pred.event)} dimensions, fewer than n_action={n}")
            command, trust = np.array(pred.event[:n]), pred.trust
            if self.params.limits is not None:
                lim = np.broadcast_to(np.asarray(self.params.limits), (n,))
                command = np.clip(command, -lim, lim)
        state.last = command
        return self.command(tick, command, trust)
