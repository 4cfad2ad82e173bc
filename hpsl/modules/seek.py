"""Turn towards a familiar view when the learned inverse model has had no answer for a while.

PSL's laser events depend on the heading: a robot that stands where the teacher drove,
but facing another way, sees a scan no hypothesis matches, and the reactive fallback
then wanders wherever there is room (Paper VI names this as the main cause of its
failures: "the directions at which the robot reached these positions were different,
producing different laser scans"). :class:`ViewSeeker` learns the laser scans of the
demonstrations and, once the inverse model has had trust 0 for ``patience`` ticks,
asks which rotation on the spot would make the current scan most like one of them: a
turn by ``k`` beam spacings shifts the scan by ``k`` beams, ``new[i] = old[i + k]``, the
beams turned in from behind unknown. When the best rotation's scan is familiar
(its mean membership ``1 - |Δ| / eps`` over the known beams at least ``familiar``) and
clearly more familiar than the scan straight ahead (by ``min_gain``), it turns the
robot on the spot that way, re-judging every tick, until the familiar view is within a
beam of straight ahead; then it stays quiet for ``cooldown`` ticks so that the
fallback drives on and PSL can pick the behavior up. It never drives forward itself.

It seeks only the views of the behavior the robot is doing: it reads the
responsibilities the observation layer's prediction was made under (the ``prior`` of
the prediction on ``prediction_topic``, the context layer's ``λ`` of the tick before)
and acts only while one context holds at least ``decided`` of them, turning towards
that context's views alone. While the
behavior is undecided it does not guess (in the apartment, with all four behaviors as
contexts, a robot started in area 10 was turned towards Serve's views along the table and
drove Serve's lap instead of the way to the kitchen). Without a layer above the
observation layer (no ``prior``), or with ``prediction_topic=None``, it seeks every view.

Its commands carry a small positive trust while it turns (the arbiter takes it before
the fallback, after the learned inverse) and trust 0 otherwise; it publishes on
``<name>/command`` (default name ``"seek"``).
"""

from __future__ import annotations

from typing import Any, Sequence

import attrs
import numpy as np

from hpsl.bus import Input, Topic
from hpsl.layers.base import Inputs, LayerState, Outputs, RunInfo
from hpsl.layers.messages import Command, EventPrediction, RobotEvent
from hpsl.modules.base import CommandModule

__all__ = ["SeekParams", "SeekState", "ViewSeeker"]

#: The trust of a seeking turn: above the arbiter's default threshold (0), below any real match.
SEEK_TRUST = 1e-3


@attrs.frozen
class SeekParams:
    """Parameters of :class:`ViewSeeker`.

    Attributes
    ----------
    patience
        Ticks in a row with the inverse model's trust at 0 before a seek is considered.
    familiar
        Mean laser membership the best rotated scan needs to be worth turning to.
    min_gain
        How much more familiar than the scan straight ahead it must be.
    max_shift
        Largest rotation considered, in beam spacings either way (the overlap with the
        current scan shrinks with it; at least ``min_overlap`` beams must stay known).
    min_overlap
        Beams the rotated scan must still know.
    turn_speed
        Angular speed of a seeking turn (rad/s).
    cooldown
        Ticks after a seek (or a judgement that no turn helps) before the next one.
    max_turn_ticks
        A seek ends after this many ticks whatever the scans say.
    keep
        A demonstration scan is kept as a view when its mean membership against the
        last kept one is below ``keep`` (consecutive scans at 20 Hz are nearly equal).
    min_speed
        ... and when the teacher's next command drives forward faster than this (m/s,
        the first action dimension): a view is worth turning to only if the teacher
        drove on from it.
    backoff
        Each seek that ends without the inverse model finding an answer multiplies the
        next cooldown by this (reset when it answers), so that a robot in a corner whose
        familiar view is a wall does not turn to it forever.
    decided
        The share of the responsibilities one context needs before the seeker acts for it.
    laser_prefix
        Event dimensions whose layout name starts with it are the laser ranges.
    """

    patience: int = 5
    familiar: float = 0.6
    min_gain: float = 0.05
    max_shift: int = 10
    min_overlap: int = 8
    turn_speed: float = 0.6
    cooldown: int = 40
    max_turn_ticks: int = 80
    keep: float = 0.95
    min_speed: float = 0.05
    backoff: float = 2.0
    decided: float = 0.5
    laser_prefix: str = "laser"

    def __attrs_post_init__(self) -> None:
        for name in ("patience", "max_shift", "min_overlap", "cooldown", "max_turn_ticks"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ValueError(f"{name} must be a whole number >= 0, got {value!r}")
        if self.min_overlap < 1:
            raise ValueError(f"min_overlap must be >= 1, got {self.min_overlap!r}")
        for name in ("familiar", "keep", "decided"):
            value = getattr(self, name)
            if not 0.0 < value <= 1.0:
                raise ValueError(f"{name} must be in (0, 1], got {value!r}")
        if not 0.0 <= self.min_gain < 1.0:
            raise ValueError(f"min_gain must be in [0, 1), got {self.min_gain!r}")
        if not self.turn_speed > 0:
            raise ValueError(f"turn_speed must be > 0, got {self.turn_speed!r}")
        if not self.backoff >= 1.0:
            raise ValueError(f"backoff must be >= 1, got {self.backoff!r}")


class SeekState(LayerState):
    """The demonstrations' laser views (learned) and the seek in progress (running)."""

    def __init__(self, seed: int | None = None):
        super().__init__(seed)
        self.views = np.zeros((0, 0))   # (N, beams) laser scans scaled by 1 / eps
        self.labels = np.zeros(0, dtype=np.int64)  # the context (index into contexts) of each view
        self.contexts: tuple[str, ...] = ()
        self._by_context: dict[str, np.ndarray] | None = None  # views split by context, made when first asked
        self.beams: np.ndarray | None = None
        self.n_action = 2
        self.inv_eps: np.ndarray | None = None
        self.left = 1.0  # +1 when the beam angles grow with the index (a left turn shifts the scan up)
        self._clear_running()

    def _clear_running(self) -> None:
        self.idle = 0          # ticks in a row without a learned answer
        self.direction = 0.0   # +1 turning left, -1 right, 0 not seeking
        self.turned = 0        # ticks of the current seek
        self.quiet = 0         # cooldown ticks left
        self.failed = 0        # seeks in a row after which the inverse model still had no answer

    def views_of(self, context: str) -> np.ndarray | None:
        """The views of ``context`` (``None`` when it has none), split once per training."""
        if self._by_context is None:
            self._by_context = {c: self.views[self.labels == i] for i, c in enumerate(self.contexts)}
        views = self._by_context.get(context)
        return views if views is not None and len(views) else None

    def learned(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        if not self.views.size:
            return {}, {}
        return {"contexts": list(self.contexts)}, {"views": self.views, "labels": self.labels}

    def restore(self, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        if "views" in arrays:
            views = np.asarray(arrays["views"], dtype=float)
            labels = np.asarray(arrays.get("labels", ()))
            contexts = meta.get("contexts")
            if views.ndim != 2 or not len(views) or not np.all(np.isfinite(views)):
                raise ValueError(f"views must be a non-empty finite 2-D array, got shape {views.shape}")
            if not isinstance(contexts, list) or not all(isinstance(c, str) for c in contexts) or not contexts:
                raise ValueError(f"contexts must be a non-empty list of names, got {contexts!r}")
            if labels.shape != (len(views),) or labels.dtype.kind not in "iu" or \
                    (labels.size and not 0 <= labels.min() <= labels.max() < len(contexts)):
                raise ValueError(f"labels must be {len(views)} context indices below {len(contexts)}")
            self.views, self.labels, self.contexts = views, labels.astype(np.int64), tuple(contexts)
            self._by_context = None
        super().restore(meta, arrays)

    def _snapshot(self) -> dict[str, Any]:
        return {"idle": self.idle, "direction": self.direction, "turned": self.turned, "quiet": self.quiet,
                "failed": self.failed, "contexts": self.contexts,
                "views": len(self.views)}


def _laser_dims(name: str, layout: Any, prefix: str) -> tuple[np.ndarray, np.ndarray]:
    """Indices and widths of the laser dimensions of ``layout``."""
    if layout is None or getattr(layout, "eps", None) is None:
        raise ValueError(f"{name!r} needs demonstrations (and a run) with an EventLayout naming laser dimensions and widths")
    beams = np.array([i for i, n in enumerate(layout.names) if n.startswith(prefix)], dtype=int)
    if len(beams) == 0:
        raise ValueError(f"{name!r}: no dimension of the layout is named {prefix!r}*")
    return beams, np.asarray(layout.eps, dtype=float)[beams]


def best_rotation(views: np.ndarray, scan: np.ndarray, max_shift: int, min_overlap: int
                  ) -> tuple[np.ndarray, np.ndarray]:
    """For each shift ``k`` in ``-max_shift..max_shift`` the best mean membership of the scan
    turned by ``k`` beams (``scan[i + k]``, both scaled by ``1 / eps``) against ``views``,
    over the beams it still knows; ``-inf`` where fewer than ``min_overlap`` are known.
    Returns ``(shifts, memberships)``."""
    n = scan.shape[0]
    shifts = np.arange(-max_shift, max_shift + 1)
    best = np.full(len(shifts), -np.inf)
    for j, k in enumerate(shifts):
        lo, hi = max(0, -k), min(n, n - k)
        if hi - lo < min_overlap:
            continue
        m = np.clip(1.0 - np.abs(views[:, lo:hi] - scan[lo + k:hi + k]), 0.0, 1.0).mean(axis=1)
        best[j] = float(m.max())
    return shifts, best


class ViewSeeker(CommandModule):
    """Turn on the spot towards the most familiar view when the inverse model is lost."""

    default_name = "seek"
    params_type = SeekParams
    spec_fields = ("event_topic", "inverse_topic", "prediction_topic")

    def __init__(self, params: SeekParams | None = None, *, name: str | None = None, period: int = 1,
                 event_topic: str = "robot/event", inverse_topic: str = "inverse/command",
                 prediction_topic: str | None = "observation/prediction"):
        super().__init__(params, name=name, period=period)
        self.event_topic = event_topic
        self.inverse_topic = inverse_topic
        self.prediction_topic = prediction_topic

    @property
    def inputs(self) -> tuple[Input, ...]:
        own = (Input(Topic(self.event_topic, RobotEvent)), Input(Topic(self.inverse_topic, Command)))
        return own if self.prediction_topic is None else own + (Input(Topic(self.prediction_topic, EventPrediction)),)

    def new_state(self, seed: int | None = None) -> SeekState:
        return SeekState(seed)

    def train(self, state: SeekState, demonstrations: Sequence[Any]) -> None:
        """Keep the demonstrations' laser scans, one per noticeable change of view."""
        demonstrations = list(demonstrations)
        if not demonstrations:
            raise ValueError(f"{self.name!r}: train needs at least one demonstration")
        layout = next((d.layout for d in demonstrations if getattr(d, "layout", None) is not None), None)
        beams, eps = _laser_dims(self.name, layout, self.params.laser_prefix)
        views, labels, contexts = [], [], []
        for i, demo in enumerate(demonstrations):
            label = str(getattr(demo, "label", "default"))
            if label not in contexts:
                contexts.append(label)
            events = np.asarray(demo.events, dtype=float)
            if events.ndim != 2 or events.shape[1] <= beams.max() or not np.isfinite(events).all():
                raise ValueError(f"demonstration #{i} needs finite (T, {layout.dim}) events, got shape {events.shape}")
            scans = events[:-1, beams] / eps
            # only views from which the teacher drove on: a final stop facing the TV looks
            # like any wall close ahead, and turning to face one leads nowhere
            driving = events[1:, 0] > self.params.min_speed
            last = None
            for scan in scans[driving]:
                if last is None or np.clip(1.0 - np.abs(scan - last), 0.0, 1.0).mean() < self.params.keep:
                    views.append(scan)
                    labels.append(contexts.index(label))
                    last = scan
        if not views:
            raise ValueError(f"{self.name!r}: no demonstration drives forward faster than min_speed={self.params.min_speed}")
        state.views, state.labels, state.contexts = np.array(views), np.array(labels, dtype=np.int64), tuple(contexts)
        state._by_context = None
        state.trained = True

    def start(self, state: SeekState, info: RunInfo) -> None:
        beams, eps = _laser_dims(self.name, info.layout, self.params.laser_prefix)
        if state.views.size and state.views.shape[1] != len(beams):
            raise ValueError(f"{self.name!r}: trained on {state.views.shape[1]} laser beams, the run has {len(beams)}")
        if info.layout.n_action != 2:
            raise ValueError(f"{self.name!r} turns a differential drive (v, omega); the layout has "
                             f"{info.layout.n_action} action dimensions")
        # a turn to the left (omega > 0) brings in the beams of higher angle
        state.left = 1.0
        if info.laser_angles is not None:
            steps = np.diff(np.asarray(info.laser_angles, dtype=float))
            if not (np.all(steps > 0) or np.all(steps < 0)):
                raise ValueError(f"{self.name!r} needs the beam angles in order (evenly spread)")
            state.left = 1.0 if steps[0] > 0 else -1.0
        state.beams, state.n_action = beams, int(info.layout.n_action)
        state.inv_eps = 1.0 / eps

    def step(self, state: SeekState, tick: int, inputs: Inputs) -> Outputs:
        if not state.trained:
            raise ValueError(f"{self.name!r} has not been trained")
        if state.beams is None:
            raise ValueError(f"{self.name!r} was not started; run it inside a Stack")
        msg, learned = inputs[self.event_topic], inputs[self.inverse_topic]
        if msg is None:
            raise ValueError(f"{self.name!r}: no event on {self.event_topic!r} at tick {tick}")
        p = self.params
        quiet = np.zeros(state.n_action)
        if learned is not None and learned.trust > 0:
            state.idle, state.direction, state.turned, state.failed = 0, 0.0, 0, 0
            return self.command(tick, quiet, 0.0)
        state.idle += 1
        if state.quiet:
            state.quiet -= 1
            return self.command(tick, quiet, 0.0)
        if not state.direction and state.idle < p.patience:
            return self.command(tick, quiet, 0.0)
        views = self._views_of_the_behavior(state, inputs)
        if views is None:  # undecided which behavior this is: do not guess
            state.direction, state.turned = 0.0, 0
            return self.command(tick, quiet, 0.0)
        scan = np.asarray(msg.event, dtype=float)[state.beams] * state.inv_eps
        shifts, best = best_rotation(views, scan, p.max_shift, p.min_overlap)
        if state.direction:  # judge only the side being turned to (and straight ahead)
            best = np.where(np.sign(shifts) == -state.direction, -np.inf, best)
        j = int(np.argmax(best))
        k, ahead = int(shifts[j]), float(best[shifts == 0][0])
        state.turned += 1 if state.direction else 0
        worth = best[j] >= p.familiar and best[j] - ahead >= p.min_gain and abs(k) >= 2
        if not worth or state.turned > p.max_turn_ticks:
            if state.direction:
                state.failed += 1
            state.quiet = int(round(p.cooldown * p.backoff ** state.failed))
            state.direction, state.turned = 0.0, 0
            return self.command(tick, quiet, 0.0)
        # a scan turned by +k beams is what the robot sees after turning towards the beams
        # of higher index: left when the angles grow with the index
        state.direction = float(np.sign(k))
        command = quiet.copy()
        command[1] = state.direction * state.left * p.turn_speed
        return self.command(tick, command, SEEK_TRUST)

    def _views_of_the_behavior(self, state: SeekState, inputs: Inputs) -> np.ndarray | None:
        """The views of the context holding at least ``decided`` of the responsibilities the
        prediction was made under (every view without them); ``None`` when no context
        does or it has no views."""
        pred = inputs[self.prediction_topic] if self.prediction_topic is not None else None
        resp = None if pred is None else pred.prior
        if resp is None:
            return state.views
        if not len(resp.lam):
            return None
        top = int(np.argmax(resp.lam))
        if resp.lam[top] < self.params.decided:
            return None
        return state.views_of(resp.contexts[top])
