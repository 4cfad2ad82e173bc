"""The stacks the experiments run, built by public functions so anybody can evaluate them."""

from __future__ import annotations

from typing import Any

__all__ = ["PRESETS", "apartment_stack"]

PRESETS = ("controller", "paper")
SWITCHING_STAY = 0.999
"""The controller preset's context layer: the share a context keeps from tick to tick."""


def apartment_stack(preset: str = "controller", *, timing: str = "change", context: Any = None,
                    recognition: Any = True, seed: int | None = 0, **observation: Any) -> Any:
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
        The context layer: ``None`` for the Bayesian context layer (recognition; with the
        controller preset a switching prior, ``ContextParams(stay=0.999)``, instead of
        Paper VII's floor, chosen on tuning seed 0 where its held-out recognition error
        was 0.046 against 0.066; the report-seed figures are in ``docs/results.md``), or a
        layer for its place, e.g.
        ``ClampedContextLayer(responsibilities={"ToTV": 1})`` to command a behavior.
    recognition
        With the controller preset, ``True`` (default) adds the recognition layer
        (:class:`hpsl.layers.RecognitionLayer`, its default settings): it reports which behavior is
        going on, on ``recognition/responsibility``, and steers nothing (the robot
        drives the same with or without it); ``False``: none; or a layer for its place.
        The paper preset has none unless given one.
    seed
        The stack's seed.
    observation
        Further :class:`hpsl.layers.ObservationParams` fields, overriding the preset's.
    """
    from hpsl.layers import BayesianContextLayer, ContextParams, ObservationLayer, ObservationParams
    from hpsl.modules import default_modules
    from hpsl.stack import Stack

    if preset not in PRESETS:
        raise ValueError(f"unknown preset {preset!r}; choose one of {PRESETS}")
    if preset == "controller":
        params = ObservationParams.controller(timing=timing, **observation)
    else:
        params = ObservationParams(timing=timing, **observation)
    if context is None:
        context = BayesianContextLayer(ContextParams(stay=SWITCHING_STAY) if preset == "controller" else None)
    layers = [ObservationLayer(params), context]
    if recognition is True and preset == "controller":
        from hpsl.layers import RecognitionLayer
        layers.append(RecognitionLayer())
    elif recognition not in (True, False, None):
        layers.append(recognition)
    return Stack(layers, default_modules(), seed=seed)
