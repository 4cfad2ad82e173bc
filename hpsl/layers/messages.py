"""The message classes exchanged by the shipped layers, modules and the robot source.

Every class is a frozen attrs record (see :class:`hpsl.bus.Message`); arrays are
stored as read-only copies so that a subscriber cannot change what another one
reads.
"""

from __future__ import annotations

from typing import Any, Sequence

import attrs
import numpy as np

from hpsl.bus import Message, frozen_array, optional_frozen_array

__all__ = [
    "Command",
    "ContextMatch",
    "EventPrediction",
    "ExpectedObservation",
    "LaserScan",
    "Responsibility",
    "RobotEvent",
    "RobotPose",
]


def _names(value) -> tuple[str, ...]:
    return tuple(str(v) for v in value)


def _expectation(value: Any) -> tuple[tuple[str, float], ...] | None:
    """``None``, or ``{context: weight}`` (or its pairs) as pairs in the given order, weights finite and >= 0."""
    if value is None:
        return None
    pairs = tuple((str(c), float(w)) for c, w in (value.items() if hasattr(value, "items") else value))
    if not pairs or any(not np.isfinite(w) or w < 0 for _, w in pairs) or sum(w for _, w in pairs) <= 0:
        raise ValueError(f"Responsibility: expected must map contexts to finite weights >= 0, not all 0, "
                         f"got {value!r}")
    if len({c for c, _ in pairs}) != len(pairs):
        raise ValueError(f"Responsibility: expected names a context twice: {value!r}")
    return pairs


@attrs.frozen(kw_only=True, eq=False)
class RobotEvent(Message):
    """The sensory-motor event ``e_t = (u_{t-1}, y_t)`` the source produced this tick."""

    event: np.ndarray = attrs.field(converter=frozen_array)
    time: float = attrs.field(converter=float)
    """Simulation time in seconds (``tick * dt`` for sources without a clock)."""


@attrs.frozen(kw_only=True, eq=False)
class RobotPose(Message):
    """Robot pose ``(x, y, theta)`` in the world frame, and whether it bumped last step."""

    pose: np.ndarray = attrs.field(converter=frozen_array)
    bumped: bool = attrs.field(converter=bool)


@attrs.frozen(kw_only=True, eq=False)
class LaserScan(Message):
    """Laser ranges (m) and beam angles (rad, robot frame) at this tick."""

    ranges: np.ndarray = attrs.field(converter=frozen_array)
    angles: np.ndarray = attrs.field(converter=frozen_array)


@attrs.frozen(kw_only=True, eq=False)
class EventPrediction(Message):
    """The observation layer's prediction ``ê_{t+1}`` and how the last one fared.

    Attributes
    ----------
    event
        Predicted next event (D,), or ``None`` when no hypothesis matched.
    trust
        Trust of that prediction in [0, 1] (0 when there is none).
    observed
        The event ``e_t`` the prediction was made after.
    error
        How far ``e_t`` lay from the prediction made at ``t-1``, as the cone
        distance ``max_d |e_d - ê_d| / eps_d`` (0 = exact, >= 1 outside every
        cone); ``None`` when there was no prediction to compare.
    hypothesis
        Index of the top-weighted hypothesis, or ``None``.
    library_size
        Number of hypotheses in the learner.
    prior
        The responsibilities from the layer above that the prediction was made under
        (its ``λ`` of the tick before), or ``None`` without a layer above.
    """

    event: np.ndarray | None = attrs.field(converter=optional_frozen_array)
    trust: float = attrs.field(converter=float)
    observed: np.ndarray = attrs.field(converter=frozen_array)
    error: float | None = None
    hypothesis: int | None = None
    library_size: int = 0
    prior: "Responsibility | None" = None


@attrs.frozen(kw_only=True, eq=False)
class ContextMatch(Message):
    """Bottom-up evidence: per context ``C`` the match ``Ê^C_t(e_t)`` of the observed event."""

    contexts: tuple[str, ...] = attrs.field(converter=_names)
    match: np.ndarray = attrs.field(converter=frozen_array)

    def __attrs_post_init__(self) -> None:
        if self.match.shape != (len(self.contexts),):
            raise ValueError(f"ContextMatch: {len(self.contexts)} contexts but match has shape {self.match.shape}")


UNDECIDED = "undecided"
"""What :func:`dominant_context` names when the top responsibilities tie."""


def dominant_context(contexts: Sequence[str], lam: Any, tol: float = 1e-6) -> str:
    """The context with the largest ``λ``, or :data:`UNDECIDED` when the top two are within ``tol``
    (at the start of a run all contexts weigh the same: that is no decision for the first one)."""
    lam = np.asarray(lam, dtype=float)
    if lam.size == 0:
        return ""
    order = np.argsort(-lam, kind="stable")
    if lam.size > 1 and lam[order[0]] - lam[order[1]] <= tol:
        return UNDECIDED
    return contexts[int(order[0])]


@attrs.frozen(kw_only=True, eq=False)
class Responsibility(Message):
    """A distribution ``λ`` over contexts (sums to 1), with its dominant context.

    Published by context layers, both down (the prior of the layer below, read
    one tick later) and up (the evidence of the layer above).

    Attributes
    ----------
    predicted_next
        The context a responsibility predictor expects next (``None`` if it
        has no prediction or the layer is not a predictor).
    expected
        What the publisher expects of the layer *below* it, over that layer's
        contexts, as ``(context, weight)`` pairs (an :class:`hpsl.layers.OrderLayer`: the
        context going on and the one predicted next); ``None``: no expectation.
    begins
        A new behavior begins now (an order layer found the one going on done): the
        observation layer below starts its history again, as at the start of a run, so
        the next behavior meets the history its demonstrations began with. A context
        layer passes it on from the layer above.
    """

    contexts: tuple[str, ...] = attrs.field(converter=_names)
    lam: np.ndarray = attrs.field(converter=frozen_array)
    dominant: str = ""
    predicted_next: str | None = None
    expected: tuple[tuple[str, float], ...] | None = attrs.field(default=None, converter=_expectation)
    begins: bool = attrs.field(default=False, converter=bool)

    def __attrs_post_init__(self) -> None:
        if self.lam.shape != (len(self.contexts),):
            raise ValueError(f"Responsibility: {len(self.contexts)} contexts but lam has shape {self.lam.shape}")

    def as_dict(self) -> dict[str, float]:
        """``{context: λ(context)}``, the form :meth:`FuzzyPSL.predict` takes."""
        return {c: float(v) for c, v in zip(self.contexts, self.lam)}

    def expected_dict(self) -> dict[str, float] | None:
        """:attr:`expected` as ``{context: weight}`` (``None`` when there is none)."""
        return None if self.expected is None else dict(self.expected)


@attrs.frozen(kw_only=True, eq=False)
class Command(Message):
    """A motor command (n_action,) with the trust of whoever produced it."""

    command: np.ndarray = attrs.field(converter=frozen_array)
    trust: float = attrs.field(converter=float)
    chosen: str = ""
    """For an arbiter's output: the name of the module whose command won."""
    urgent: bool = attrs.field(default=False, converter=bool)
    """A safety command (the fallback about to touch an obstacle, or backing off):
    :class:`hpsl.modules.TrustArbiter` lets it win whatever the trust of the others."""


@attrs.frozen(kw_only=True, eq=False)
class ExpectedObservation(Message):
    """A forward model's expected next observation ``ŷ_{t+1}`` and the miss of the last one."""

    expected: np.ndarray | None = attrs.field(converter=optional_frozen_array)
    error: np.ndarray | None = attrs.field(default=None, converter=optional_frozen_array)
    """``y_t - ŷ_t`` per sensor dimension, ``None`` without an expectation for ``t``."""
