"""The apartment demonstrations the recognition benchmarks share (not a benchmark itself)."""

from __future__ import annotations

from typing import Any


def training_and_held_out(held: int) -> tuple[dict[str, list[Any]], list[Any]]:
    """The ``hpsl`` job's training set (teacher seed 0, 10 demonstrations per behavior, by
    behavior) and ``held`` rounds of one held-out demonstration per behavior (a second
    teacher, seed 1000), in that order, in DART."""
    from hpsl.teacher import Teacher, apartment_behaviors
    from hpsl.worlds.builtin import apartment
    from hpsl.worlds.dart import DartWorld

    behaviors = apartment_behaviors()
    teacher = Teacher(DartWorld(apartment(), seed=0), seed=0)
    by = {n: teacher.demonstrations(b, n=10) for n, b in behaviors.items()}
    judge = Teacher(DartWorld(apartment(), seed=1000), seed=1000)
    return by, [judge.demonstrate(b) for _ in range(held) for b in behaviors.values()]
