"""Scripted demonstrations in the fake room, shared by the examples.

Two behaviors a teacher could show with a joypad: ``wander`` (drive ahead, turn left
when a wall comes near) and ``circle`` (drive a circle to the left). Both start from
their own pose, so the robot can tell them apart from its first scan.
"""

from __future__ import annotations

import numpy as np

from hpsl.testing import record_demonstration
from hpsl.worlds import FakeWorld, room

STARTS = {"wander": (1.5, 2.0, 0.0), "circle": (4.0, 1.2, 1.57)}


def wander(event: np.ndarray, tick: int) -> np.ndarray:
    ahead = event[2 + 8:2 + 12].min()  # the four middle beams of the 20-beam laser
    return np.array([0.3, 0.8 if ahead < 1.2 else 0.0])


def circle(event: np.ndarray, tick: int) -> np.ndarray:
    return np.array([0.2, 0.5])


POLICIES = {"wander": wander, "circle": circle}


def demonstrations(order=("wander", "circle"), ticks: int = 200):
    """One demonstration per name in ``order``, each recorded in a fresh room."""
    return [record_demonstration(FakeWorld(room(), seed=i), POLICIES[name], ticks, name, seed=i, start=STARTS[name])
            for i, name in enumerate(order)]


def switching_run(segments=(("wander", 150), ("circle", 150)), seed: int = 7) -> tuple[np.ndarray, list[str]]:
    """Fresh recordings of the behaviors one after the other, and the true label per event.

    Each segment is recorded anew (new sensor noise) from its behavior's start, so
    the sequence is what the robot would sense if the driver switched behavior
    where it was demonstrated. A switch elsewhere would show the layers scans
    they never saw, with no hypothesis matching at all.
    """
    events, labels = [], []
    for i, (name, ticks) in enumerate(segments):
        demo = record_demonstration(FakeWorld(room(), seed=seed + i), POLICIES[name], ticks, name,
                                    seed=seed + i, start=STARTS[name])
        events.append(demo.events)
        labels += [name] * ticks
    return np.vstack(events), labels
