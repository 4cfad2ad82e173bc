"""What every module that sends a command shares: its ``<name>/command`` topic."""

from __future__ import annotations

import numpy as np

from hpsl.bus import Topic
from hpsl.layers.base import LayerBase, Outputs
from hpsl.layers.messages import Command

__all__ = ["CommandModule"]


class CommandModule(LayerBase):
    """A module whose one output is a :class:`Command` on ``<name>/command``."""

    @property
    def command_topic(self) -> Topic:
        return Topic(f"{self.name}/command", Command)

    @property
    def outputs(self) -> tuple[Topic, ...]:
        return (self.command_topic,)

    def command(self, tick: int, command: np.ndarray, trust: float, **extra) -> Outputs:
        """The step's output: ``command`` with its ``trust`` on :attr:`command_topic`."""
        return {self.command_topic.name: Command(tick=tick, source=self.name, command=command,
                                                 trust=trust, **extra)}
