"""The order layer: PSL over the sequence of behaviors, one library per routine (SPEC section 5,
the dissertation's chapter 3.2).

A *routine* is a demonstration of several behaviors one after the other: its
``step_labels`` name the behavior in charge at each tick and its ``label`` names the
routine (a label that is none of its step labels). :meth:`hpsl.stack.Stack.train`
gives the routines whole to a layer that learns composites (this one); every other
layer and module learns the behaviors from the single demonstrations and the
routines cut into one demonstration per behavior (:func:`split_composites`).

The layer sits over a context layer and runs on that layer's events, not on ticks:
its event is the dominant context below (share at least ``dominance``) when it
differs from the last one — the layer below changed its mind. Each routine's
discrete PSL, trained on the routine's compressed behavior sequences, predicts the
behavior that comes next from the behaviors seen so far, so two routines that share
a beginning (Wake -> ToKitchen -> ... and Wake -> ToTV) part only by history.

Its own ``λ`` is over routines. Unclamped it is recognized: at each event a routine
that predicted the behavior now dominant keeps its share, one that did not is scaled
by ``miss``; clamped (``clamp=...`` or :meth:`OrderLayer.clamp`) it is set from
outside — "do routine B" — from the same trained stack.

Top-down it publishes, besides ``predicted_next``, an *expectation* of the layer
below (:attr:`hpsl.layers.Responsibility.expected`): the behavior going on keeps
``1 - expect_next`` and the one predicted next gets ``expect_next`` (summed over
routines by their ``λ``; before the first event, the routines' first behaviors).
A Bayesian context layer weighs its prior by it (:attr:`ContextParams.expectation`),
so a behavior the routine does not hold now cannot take over, and the predicted
one is ready when the present one ends. When the present behavior is done (see
:class:`OrderParams`) and the routines agree on the next one, the message says a new
behavior ``begins``: the observation layer starts its history again with the start
marker, as the next behavior's demonstrations began.

Told the routine, the layer performs it. Not told, it recognizes the routine, but on
fresh apartment demonstrations it then recognizes the behaviors worse than two layers
do (``benchmarks/routine_switches.py``): use it clamped.
"""

from __future__ import annotations

from collections import deque
from typing import Any, Sequence

import attrs
import numpy as np

from hpsl.bus import Input, Topic
from hpsl.layers.base import Inputs, Outputs, RunInfo, learner_from_bytes, learner_to_bytes
from hpsl.layers.context import ContextLayerBase, ContextState, _normalised, _unit
from hpsl.layers.messages import Responsibility, RobotEvent
from hpsl.layers.psl_context import _compressed

__all__ = ["OrderLayer", "OrderParams", "OrderState", "composite_steps", "split_composites"]


def _runs(labels: Sequence[str]) -> list[tuple[str, int, int]]:
    """``(label, first, end)`` for each run of equal labels."""
    out, first = [], 0
    for t in range(1, len(labels) + 1):
        if t == len(labels) or labels[t] != labels[first]:
            out.append((labels[first], first, t))
            first = t
    return out


def composite_steps(demo: Any) -> list[str] | None:
    """The compressed behavior sequence of a routine demonstration, or ``None`` when
    ``demo`` is a single behavior (fewer than two step labels, or its label among them)."""
    steps = _compressed(list(getattr(demo, "step_labels", None) or ()))
    if len(steps) < 2 or demo.label in steps:
        return None
    return steps


def split_composites(demonstrations: Sequence[Any]) -> list[Any]:
    """The demonstrations the layers below an order layer learn from: every routine cut into
    one demonstration per behavior (its step labels' runs, each labelled with its behavior),
    single behaviors as they are.

    Measured on tuning seed 0 (``hpsl experiment routine --seed 0``, DART): the layers below
    trained on the single demonstrations only, the clamped depth-3 stack performed the
    behaviors of Breakfast in order in 20 of 20 runs but ToTV, handed over in the kitchen
    facing south where Serve's lap ends and no single ToTV demonstration starts, stood still
    there in 18 (2 of 20 performed Breakfast); with the pieces, 4 of 4 performed Breakfast
    and 4 of 4 News. (In the fake world the pieces made ToTV from the corridor go round the
    table, stopping at the TV in 1 of 9 runs of News against 9 of 9: the fake world is not
    where the experiments are judged.)
    """
    import attrs as _attrs

    out = []
    for demo in demonstrations:
        if composite_steps(demo) is None:
            out.append(demo)
            continue
        for label, first, end in _runs(list(demo.step_labels)):
            changes: dict[str, Any] = {"label": label, "events": demo.events[first:end],
                                       "step_labels": (label,) * (end - first)}
            for name in ("poses", "timestamps"):
                value = getattr(demo, name, None)
                if value is not None:
                    changes[name] = np.asarray(value)[first:end]
            out.append(_attrs.evolve(demo, **changes))
    return out


@attrs.frozen
class OrderParams:
    """Parameters of the order layer.

    Attributes
    ----------
    dominance
        A behavior below becomes an event with at least this share of ``λ``.
    expect_next
        The share of the expectation sent down that goes to the predicted next behavior
        (the present one keeps the rest).
    miss
        Factor on a routine's share when it did not predict the behavior that came.
    floor
        Smallest share any routine keeps, so that it can recover.
    clamp
        ``None``: recognize the routine; a routine's name: perform it.
    still_ticks, still_below
        The behavior going on is *done* once the robot, having moved since it took over,
        has stood still (every action of its events within ``still_below``) for
        ``still_ticks`` ticks (20: the second every demonstrated behavior with a goal
        ends standing still); the expectation sent down then goes to the predicted next
        behavior alone.
    overdue
        The behavior going on is also done once the robot's motion since it took over
        (the sum over ticks of the norm of the action part of its events: odometry from
        its own commands) reaches ``overdue`` times the most any demonstration of it in
        the routine needed — a lap that ends where it began never stands still long.
        Motion, not ticks: a robot slow to set off is not overdue. ``None``: never.
    done_share
        Standing still makes a behavior done only once its motion has reached this
        share of the most a demonstration of it needed (a behavior that took over where
        it cannot go on has not done its part).
    """

    dominance: float = attrs.field(default=0.6, validator=_unit("dominance"))
    expect_next: float = attrs.field(default=0.5, validator=_unit("expect_next"))
    miss: float = attrs.field(default=0.1, validator=_unit("miss"))
    floor: float = attrs.field(default=1e-3, validator=_unit("floor"))
    clamp: str | None = attrs.field(default=None)
    still_ticks: int = attrs.field(default=20)
    still_below: float = attrs.field(default=0.01)
    overdue: float | None = attrs.field(default=1.2)
    done_share: float = attrs.field(default=0.5, validator=_unit("done_share"))

    @overdue.validator
    def _check_overdue(self, _a: Any, value: Any) -> None:
        if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))
                                  or not np.isfinite(value) or value <= 0):
            raise ValueError(f"overdue must be None or a finite number > 0, got {value!r}")

    @still_ticks.validator
    def _check_still_ticks(self, _a: Any, value: Any) -> None:
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise ValueError(f"still_ticks must be a positive int, got {value!r}")

    @still_below.validator
    def _check_still_below(self, _a: Any, value: Any) -> None:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value) or value < 0:
            raise ValueError(f"still_below must be a finite number >= 0, got {value!r}")

    @clamp.validator
    def _check_clamp(self, _a: Any, value: Any) -> None:
        if value is not None and (not isinstance(value, str) or not value):
            raise ValueError(f"clamp must be None or a routine's name, got {value!r}")


class OrderState(ContextState):
    """Routines and their libraries (learned); behaviors seen, ``λ`` over routines and the clamp (running)."""

    def __init__(self, seed: int | None = None):
        self.behaviors: tuple[str, ...] = ()
        self.libraries: dict[str, Any] = {}
        self.firsts: dict[str, tuple[str, ...]] = {}
        self.efforts: dict[str, dict[str, float]] = {}  # routine -> behavior -> most motion a demonstration needed
        self.clamped: str | None = None
        self.n_action = 0  # actions at the front of the robot's events (from the run's layout)
        super().__init__(seed)

    def learned(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        meta, arrays = super().learned()
        meta = {**meta, "behaviors": list(self.behaviors),
                "firsts": {r: list(f) for r, f in self.firsts.items()},
                "efforts": {r: dict(d) for r, d in self.efforts.items()}}
        arrays = {**arrays, **{f"library{i}": learner_to_bytes(self.libraries[r])
                               for i, r in enumerate(self.contexts)}}
        return meta, arrays

    def restore(self, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        from hpsl.psl import DiscretePSL

        behaviors, firsts, routines = meta["behaviors"], meta["firsts"], meta["contexts"]
        if not isinstance(behaviors, list) or not all(isinstance(b, str) and b for b in behaviors):
            raise ValueError(f"behaviors must be a list of names, got {behaviors!r}")
        if not isinstance(firsts, dict) or not isinstance(routines, list) or set(firsts) != set(routines) \
                or not all(isinstance(f, list) and f and set(f) <= set(behaviors) for f in firsts.values()):
            raise ValueError(f"firsts must give every routine its first behaviors, got {firsts!r}")
        efforts = meta["efforts"]
        if not isinstance(efforts, dict) or set(efforts) != set(routines) or not all(
                isinstance(d, dict) and set(d) <= set(behaviors)
                and all(isinstance(n, (int, float)) and not isinstance(n, bool) and np.isfinite(n) and n > 0
                        for n in d.values())
                for d in efforts.values()):
            raise ValueError(f"efforts must give every routine its behaviors' motion, finite and > 0, got {efforts!r}")
        self.libraries = {r: learner_from_bytes(DiscretePSL, arrays[f"library{i}"]) for i, r in enumerate(routines)}
        self.efforts = {r: {b: float(n) for b, n in d.items()} for r, d in efforts.items()}
        self.behaviors = tuple(behaviors)
        self.firsts = {r: tuple(f) for r, f in firsts.items()}
        super().restore(meta, arrays)

    def _clear_running(self) -> None:
        super()._clear_running()
        self.symbols: deque[str] = deque(maxlen=self._needed())
        self.predictions: dict[str, str | None] = {}
        self.predicted_next: str | None = None
        self.next_share = 0.0  # the share of the routines' lambda that predicts predicted_next
        self.events = 0
        self.still = 0  # ticks the robot has stood still
        self.moved = False  # the robot moved since the behavior going on took over
        self.motion = 0.0  # the robot's motion since the behavior going on took over
        self.done = False  # the behavior going on is done (see OrderParams.still_ticks)
        if self.clamped is not None and self.clamped in self.contexts:
            self.lam = self._onehot(self.clamped)

    def _needed(self) -> int:
        longest = [len(h.body) for lib in self.libraries.values() for h in lib.hypotheses]
        return max(longest, default=1) + 1

    def _onehot(self, routine: str) -> np.ndarray:
        lam = np.zeros(len(self.contexts))
        lam[self.contexts.index(routine)] = 1.0
        return lam

    def _snapshot(self) -> dict[str, Any]:
        snap = super()._snapshot()
        snap.update(behaviors=self.behaviors, symbols=tuple(self.symbols), predicted_next=self.predicted_next,
                    next_share=self.next_share,
                    clamped=self.clamped, events=self.events, still=self.still, moved=self.moved,
                    motion=self.motion, done=self.done,
                    hypotheses={r: tuple((tuple(h.body), h.head, h.hits, h.matches) for h in lib.hypotheses)
                                for r, lib in self.libraries.items()})
        return snap


class OrderLayer(ContextLayerBase):
    """Discrete PSL over the behaviors' order, per routine; recognizes or performs a routine.

    Goes over a context layer (it reads its :class:`Responsibility`)::

        Stack([ObservationLayer(...), BayesianContextLayer(...),
               OrderLayer(OrderParams(clamp="Breakfast"))], modules)

    Raises
    ------
    ValueError
        At training: no routine among the demonstrations, or the clamp is not a routine.
    """

    default_name = "order"
    params_type = OrderParams
    accepts_responsibility = True
    learns_composites = True
    """:meth:`hpsl.stack.Stack.train` gives this layer the routines whole."""
    spec_fields = ("event_topic",)

    def __init__(self, params: OrderParams | None = None, *, name: str | None = None, period: int = 1,
                 below: Topic | None = None, above: Topic | None = None, event_topic: str = "robot/event"):
        super().__init__(params, name=name, period=period, below=below, above=above)
        if not isinstance(event_topic, str) or not event_topic:
            raise ValueError(f"{self.name!r}: event_topic must be a topic name, got {event_topic!r}")
        self.event_topic = event_topic

    @property
    def inputs(self) -> tuple[Input, ...]:
        return (*super().inputs, Input(Topic(self.event_topic, RobotEvent)))

    def _expected_below(self, below: Topic) -> type:
        if below.message_type is not Responsibility:
            from hpsl.bus import WiringTypeError

            raise WiringTypeError(f"{self.name!r} (OrderLayer) goes over a context layer (Responsibility), "
                                  f"but {below.name!r} carries {below.message_type.__name__}")
        return Responsibility

    def new_state(self, seed: int | None = None) -> OrderState:
        return OrderState(seed)

    def train(self, state: OrderState, demonstrations: Sequence[Any]) -> None:
        """Learn each routine's behavior sequences and how much motion each of its behaviors
        needed; the behaviors are the single demonstrations' labels and every behavior a
        routine names."""
        from hpsl.psl import DiscretePSL

        routines: dict[str, list[list[str]]] = {}
        behaviors: dict[str, None] = {}
        efforts: dict[str, dict[str, float]] = {}
        for demo in demonstrations:
            steps = composite_steps(demo)
            if steps is None:
                behaviors.setdefault(demo.label, None)
                continue
            routines.setdefault(demo.label, []).append(steps)
            most = efforts.setdefault(demo.label, {})
            n_action = int(getattr(getattr(demo, "layout", None), "n_action", 0) or 0)
            if n_action == 0:
                continue  # no layout: which columns are actions is unknown, nothing is ever overdue
            motion = np.linalg.norm(np.asarray(demo.events, dtype=float)[:, :n_action], axis=1)
            for label, first, end in _runs(list(demo.step_labels)):
                total = float(motion[first:end].sum())
                if total > 0:
                    most[label] = max(most.get(label, 0.0), total)
        if not routines:
            raise ValueError(f"{self.name!r} learns routines: demonstrations whose step labels name two or more "
                             "behaviors under a label of their own; there are none")
        for sequences in routines.values():
            for steps in sequences:
                for b in steps:
                    behaviors.setdefault(b, None)
        clamp = self.params.clamp
        if clamp is not None and clamp not in routines:
            raise ValueError(f"{self.name!r}: clamp {clamp!r} is not a routine (have {list(routines)})")
        state.libraries = {}
        for routine, sequences in routines.items():
            lib = DiscretePSL()
            lib.learn_many(sequences)
            state.libraries[routine] = lib
        state.firsts = {r: tuple(dict.fromkeys(s[0] for s in seqs)) for r, seqs in routines.items()}
        state.efforts = efforts
        state.behaviors = tuple(behaviors)
        state.contexts = tuple(routines)
        state.clamped = clamp
        state.trained = True
        state.reset()

    # -- running
    def start(self, state: OrderState, info: RunInfo) -> None:
        state.clamped = self.params.clamp
        state.reset()
        state.n_action = int(getattr(info.layout, "n_action", 0) or 0)

    def clamp(self, state: OrderState, routine: str | None) -> None:
        """Perform ``routine`` from now on (``None``: recognize again); until the next run starts."""
        if routine is not None and routine not in state.contexts:
            raise KeyError(f"{self.name!r}: no routine {routine!r} (have {list(state.contexts)})")
        state.clamped = routine
        state.lam = state._onehot(routine) if routine is not None else np.full(len(state.contexts),
                                                                                 1.0 / len(state.contexts))

    def _event(self, state: OrderState, behavior: str) -> None:
        """A new behavior below: judge the routines' predictions of it, then predict again."""
        state.events += 1
        state.done = state.moved = False
        state.motion = 0.0
        if state.clamped is None:
            if state.symbols:
                hit = np.array([state.predictions.get(r) == behavior for r in state.contexts])
            else:
                hit = np.array([behavior in state.firsts[r] for r in state.contexts])
            lam = state.lam * np.where(hit, 1.0, self.params.miss)
            lam = np.maximum(_normalised(lam), self.params.floor)
            state.lam = _normalised(lam)
        state.symbols.append(behavior)
        state.predictions = {r: lib.predict(list(state.symbols)) for r, lib in state.libraries.items()}
        votes: dict[str, float] = {}
        for r, w in zip(state.contexts, state.lam):
            guess = state.predictions[r]
            if guess is not None and guess in state.behaviors:
                votes[guess] = votes.get(guess, 0.0) + float(w)
        state.predicted_next = max(votes, key=votes.get) if votes else None
        # how sure the routines are of it: the share of lambda that predicts it
        state.next_share = votes[state.predicted_next] / float(np.sum(state.lam)) if votes else 0.0

    def _expectation(self, state: OrderState) -> dict[str, float]:
        """What this layer expects of the layer below (see the module docstring)."""
        out: dict[str, float] = {}
        if not state.symbols:
            for r, w in zip(state.contexts, state.lam):
                for b in state.firsts[r] if w > 0 else ():
                    out[b] = out.get(b, 0.0) + float(w) / len(state.firsts[r])
            return out
        present = state.symbols[-1]
        share = 1.0 if state.done else self.params.expect_next
        for r, w in zip(state.contexts, state.lam):
            if w <= 0:
                continue
            guess = state.predictions.get(r)
            if guess is None or guess not in state.behaviors:
                out[present] = out.get(present, 0.0) + float(w)
                continue
            out[present] = out.get(present, 0.0) + float(w) * (1.0 - share)
            out[guess] = out.get(guess, 0.0) + float(w) * share
        return out

    def step(self, state: OrderState, tick: int, inputs: Inputs) -> Outputs:
        self._check_ready(state)
        msg = inputs[self.below.name]
        if msg is not None and not isinstance(msg, Responsibility):
            raise TypeError(f"{self.name!r} reads Responsibility on {self.below.name!r}, got {type(msg).__name__}")
        if msg is not None:
            unknown = [c for c in msg.contexts if c not in state.behaviors]
            if unknown:
                raise KeyError(f"{self.name!r}: the layer below reports behaviors {unknown} that no routine or "
                               f"demonstration here knows (known: {list(state.behaviors)})")
            lam = np.asarray(msg.lam, dtype=float)
            best = int(np.argmax(lam))
            if lam[best] >= self.params.dominance and (not state.symbols or state.symbols[-1] != msg.contexts[best]):
                self._event(state, msg.contexts[best])
        was_done = state.done
        event = inputs.get(self.event_topic)
        if event is not None and state.n_action > 0:
            action = np.asarray(event.event, dtype=float)[:state.n_action]
            state.motion += float(np.linalg.norm(action))
            most = None
            if state.symbols:
                routine = state.clamped or state.contexts[int(np.argmax(state.lam))]
                most = state.efforts[routine].get(state.symbols[-1])
            if most is not None and self.params.overdue is not None and state.motion >= self.params.overdue * most:
                state.done = True
            moving = np.any(np.abs(action) > self.params.still_below)
            state.still = 0 if moving else state.still + 1
            state.moved = state.moved or bool(moving)
            worked = most is None or state.motion >= self.params.done_share * most
            if state.still >= self.params.still_ticks and state.moved and worked:
                state.done = True
        # a new behavior begins only when the routines agree on which (at the dominance share)
        begins = state.done and not was_done and state.predicted_next is not None \
            and state.next_share >= self.params.dominance
        message = self._publish(state, tick, state.predicted_next)[self.up_topic.name]
        return {self.up_topic.name: attrs.evolve(message, expected=self._expectation(state), begins=begins)}
