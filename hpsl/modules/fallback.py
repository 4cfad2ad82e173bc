"""A reactive obstacle-avoidance fallback for when the learned inverse model has no answer.

It reads only the laser part of the observed event (the dimensions whose layout
name starts with ``laser_prefix``) and drives a differential-drive robot
``(v, omega)``: forward at ``cruise_speed`` scaled down as the free distance ahead
shrinks towards ``stop_distance``, turning towards the side with more room. Its
commands carry trust 0: no learned knowledge stands behind them, the arbiter uses
them only when nothing better is on offer.
"""

from __future__ import annotations

from typing import Any

import attrs
import numpy as np

from hpsl.bus import Input, Topic
from hpsl.layers.base import Inputs, LayerBase, LayerState, Outputs, RunInfo
from hpsl.layers.messages import Command, RobotEvent

__all__ = ["FallbackParams", "FallbackState", "ReactiveFallback"]


@attrs.frozen
class FallbackParams:
    """Parameters of :class:`ReactiveFallback` (distances in m, speeds in m/s and rad/s).

    Attributes
    ----------
    front_half_angle
        Beams within this angle (rad) of straight ahead count as "in front".
    fov
        Field of view assumed when the run gives no beam angles (beams evenly spread).
    """

    cruise_speed: float = 0.3
    max_turn: float = 1.0
    stop_distance: float = 0.35
    slow_distance: float = 1.0
    front_half_angle: float = 0.5
    fov: float = float(np.pi)
    laser_prefix: str = "laser"

    def __attrs_post_init__(self) -> None:
        if not 0 < self.stop_distance < self.slow_distance:
            raise ValueError("need 0 < stop_distance < slow_distance")
        if self.cruise_speed < 0 or self.max_turn <= 0:
            raise ValueError("cruise_speed must be >= 0 and max_turn > 0")


class FallbackState(LayerState):
    """Which event dimensions are laser ranges and at which angles (found at start)."""

    def __init__(self, seed: int | None = None):
        super().__init__(seed)
        self.beams: np.ndarray | None = None
        self.angles: np.ndarray | None = None
        self.n_action = 2

    def _snapshot(self) -> dict[str, Any]:
        return {"beams": None if self.beams is None else self.beams.copy(),
                "angles": None if self.angles is None else self.angles.copy()}


class ReactiveFallback(LayerBase):
    """Reactive obstacle avoidance on the laser part of the event."""

    default_name = "fallback"
    params_type = FallbackParams
    spec_fields = ("event_topic",)

    def __init__(self, params: FallbackParams | None = None, *, name: str | None = None, period: int = 1,
                 event_topic: str = "robot/event"):
        super().__init__(params, name=name, period=period)
        self.event_topic = event_topic

    @property
    def inputs(self) -> tuple[Input, ...]:
        return (Input(Topic(self.event_topic, RobotEvent)),)

    @property
    def command_topic(self) -> Topic:
        return Topic(f"{self.name}/command", Command)

    @property
    def outputs(self) -> tuple[Topic, ...]:
        return (self.command_topic,)

    def new_state(self, seed: int | None = None) -> FallbackState:
        return FallbackState(seed)

    def start(self, state: FallbackState, info: RunInfo) -> None:
        layout = info.layout
        if layout is None:
            raise ValueError(f"{self.name!r} needs a source with an EventLayout naming its laser dimensions")
        if layout.n_action != 2:
            raise ValueError(f"{self.name!r} drives (v, omega); the layout has {layout.n_action} action dimensions")
        beams = np.array([i for i, n in enumerate(layout.names) if n.startswith(self.params.laser_prefix)], dtype=int)
        if len(beams) == 0:
            raise ValueError(f"{self.name!r}: no dimension of the layout is named {self.params.laser_prefix!r}*")
        if info.laser_angles is not None:
            angles = np.asarray(info.laser_angles, dtype=float)
            if angles.shape != beams.shape:
                raise ValueError(f"{self.name!r}: {len(beams)} laser dimensions but {angles.size} beam angles")
        else:
            angles = np.linspace(-self.params.fov / 2, self.params.fov / 2, len(beams))
        state.beams, state.angles, state.n_action = beams, angles, layout.n_action

    def step(self, state: FallbackState, tick: int, inputs: Inputs) -> Outputs:
        if state.beams is None:
            raise ValueError(f"{self.name!r} was not started; run it inside a Stack")
        msg = inputs[self.event_topic]
        if msg is None:
            raise ValueError(f"{self.name!r}: no event on {self.event_topic!r} at tick {tick}")
        p = self.params
        ranges = np.asarray(msg.event, dtype=float)[state.beams]
        front = np.abs(state.angles) <= p.front_half_angle
        ahead = float(ranges[front].min()) if front.any() else float(ranges.min())
        left, right = ranges[state.angles > 0], ranges[state.angles < 0]
        room = (left.mean() if left.size else ahead) - (right.mean() if right.size else ahead)
        scale = np.clip((ahead - p.stop_distance) / (p.slow_distance - p.stop_distance), 0.0, 1.0)
        v = p.cruise_speed * scale
        # Turn harder the closer the obstacle ahead; towards the side with more room (left = +omega).
        direction = 1.0 if room >= 0 else -1.0
        omega = direction * p.max_turn * (1.0 - scale) + p.max_turn * np.tanh(room) * scale * 0.5
        command = np.array([v, omega])
        return {self.command_topic.name: Command(tick=tick, source=self.name, command=command, trust=0.0)}
