"""The stacks the experiments run, built by public functions so anybody can evaluate them."""

from __future__ import annotations

from typing import Any

__all__ = ["PRESETS", "apartment_stack"]

PRESETS = ("controller", "paper")


def apartment_stack(preset: str = "controller", *, timing: str = "change", context: Any = None,
                    seed: int | None = 0, **observation: Any) -> Any:
    """The untrained two-layer stack of the apartment experiments and the ``hpsl`` job.

    ``stack.train(demonstrations)`` on the teacher's raw demonstrations gives exactly
    what ``hpsl`` runs: the event timing (``timing="change"``: learn where something
    changes, keeping each demonstration's final stop) is a parameter of the
    observation layer, not something the caller does to the demonstrations.

    Parameters
    ----------
    preset
        ``"controller"``: :meth:`hpsl.layers.ObservationParams.controller` (the settings
        that reproduce behaviors); ``"paper"``: the papers' defaults (min conjunction,
        no match floor, Paper VII's literal match set).
    timing
        ``"change"`` (default) or ``"fixed"`` (learn every recorded event).
    context
        The context layer: ``None`` for the Bayesian context layer (recognition), or a
        layer for its place, e.g. ``ClampedContextLayer(responsibilities={"ToTV": 1})``
        to command a behavior.
    seed
        The stack's seed.
    observation
        Further :class:`hpsl.layers.ObservationParams` fields, overriding the preset's.
    """
    from hpsl.layers import BayesianContextLayer, ObservationLayer, ObservationParams
    from hpsl.modules import default_modules
    from hpsl.stack import Stack

    if preset not in PRESETS:
        raise ValueError(f"unknown preset {preset!r}; choose one of {PRESETS}")
    if preset == "controller":
        params = ObservationParams.controller(timing=timing, **observation)
    else:
        params = ObservationParams(timing=timing, **observation)
    context = BayesianContextLayer() if context is None else context
    return Stack([ObservationLayer(params), context], default_modules(), seed=seed)
