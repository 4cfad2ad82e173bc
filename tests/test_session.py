"""Session: a stack stepped one event at a time is Stack.run, tick for tick; its errors."""

from __future__ import annotations

import attrs
import numpy as np
import pytest

from hpsl.bus import LayerError, MessageRecorder, Topic, messages_equal
from hpsl.layers import (BayesianContextLayer, ContextMatch, LayerBase, ObservationLayer, ObservationParams,
                         PSLContextLayer, Responsibility)
from hpsl.modules import default_modules
from hpsl.session import Session, SessionError, Tick
from hpsl.stack import Replay, Stack
from hpsl.testing import record_demonstration, rotation_demonstrations, rotation_events
from hpsl.worlds import FakeWorld, room

START = (1.6, 2.1, 0.1)


def wander(event, tick):
    return np.array([0.3, 0.8 if event[2 + 8:2 + 12].min() < 1.2 else 0.0])


def spin(event, tick):
    return np.array([0.0, 0.8])


@pytest.fixture(scope="module")
def stack():
    demos = [record_demonstration(FakeWorld(room(), seed=1), wander, 150, "wander", seed=1, start=(1.5, 2.0, 0.0)),
             record_demonstration(FakeWorld(room(), seed=2), spin, 80, "spin", seed=2, start=(4.5, 1.5, 1.5))]
    return Stack([ObservationLayer(), BayesianContextLayer()], default_modules()).train(demos)


@pytest.fixture(scope="module")
def replay_stack():
    return Stack([ObservationLayer(ObservationParams(eps=0.3)), BayesianContextLayer(),
                  PSLContextLayer(period=5)]).train(rotation_demonstrations())


class Closing(MessageRecorder):
    """A recorder that counts its start() and close() calls."""

    def __init__(self):
        super().__init__()
        self.started = self.closed = 0

    def start(self, info):
        self.started += 1

    def close(self):
        self.closed += 1


def by_hand(stack, world, ticks, seed, start, sinks=(), keep="all"):
    """The loop a user writes around a session: the world is theirs, the stack only decides."""
    ticks_seen = []
    with stack.start(seed=seed, sinks=sinks, keep=keep, layout=world.layout, dt=world.dt,
                     laser_angles=world.laser_angles, world=world.description) as session:
        event = world.reset(seed=seed, start=start)
        for _ in range(ticks):
            command = session.step(event, pose=world.pose, bumped=world.bumped, time=world.time)
            ticks_seen.append((command, session.last))
            event = world.step(command)
    return session, ticks_seen


def assert_same_result(a, b):
    for field in ("events", "trust", "commands", "poses"):
        x, y = getattr(a, field), getattr(b, field)
        assert (x is None) == (y is None), field
        if x is not None:
            assert x.dtype == y.dtype and x.shape == y.shape and np.array_equal(x, y), field
    assert a.contexts == b.contexts and a.bumps == b.bumps
    assert set(a.responsibility) == set(b.responsibility)
    for k in a.responsibility:
        assert np.array_equal(a.responsibility[k], b.responsibility[k]), k
    sa, sb = a.summary, b.summary
    assert (sa.ticks, sa.bumps, sa.coverage, sa.mean_trust, sa.travelled, sa.regions, sa.dominant, sa.path_every) == \
        (sb.ticks, sb.bumps, sb.coverage, sb.mean_trust, sb.travelled, sb.regions, sb.dominant, sb.path_every)
    for field in ("first_pose", "last_pose", "path"):
        x, y = getattr(sa, field), getattr(sb, field)
        assert (x is None and y is None) or np.array_equal(x, y), field


def assert_same_messages(a, b):
    assert set(a.messages) == set(b.messages)
    for topic in a.messages:
        assert len(a[topic]) == len(b[topic]), topic
        for m, n in zip(a[topic], b[topic]):
            assert messages_equal(attrs.asdict(m), attrs.asdict(n)), (topic, m, n)


def test_stepping_by_hand_is_stack_run_tick_for_tick(stack):
    ref_rec, rec = MessageRecorder(), MessageRecorder()
    ref = stack.run(FakeWorld(room(), seed=5), 120, seed=3, start=START, sinks=[ref_rec])
    session, seen = by_hand(stack, FakeWorld(room(), seed=5), 120, 3, START, sinks=[rec])
    assert_same_result(session.result(), ref)
    assert_same_messages(rec, ref_rec)
    # each tick's state, as the session reports it, is what the run recorded at that tick
    dominant = ref.dominant("context")
    arbiter = ref_rec["arbiter/command"]
    prediction = ref_rec["observation/prediction"]
    for t, (command, last) in enumerate(seen):
        assert isinstance(last, Tick) and last.tick == t
        assert np.array_equal(command, ref.commands[t]) and np.array_equal(last.command, ref.commands[t])
        assert last.chosen == arbiter[t].chosen
        assert last.trust == ref.trust[t]
        assert np.array_equal(last.prediction, prediction[t].event)
        assert np.array_equal(last.event, ref.events[t]) and np.array_equal(last.pose, ref.poses[t])
        assert np.array_equal(last.responsibility["context"], ref.responsibility["context"][t])
        assert last.contexts == {"context": ("wander", "spin")} and last.dominant["context"] == dominant[t]
        assert last.messages["arbiter/command"] is not None and last.messages["robot/event"].tick == t
    assert {c for _, last in seen for c in [last.chosen]} == {"inverse"}  # the learned behavior drove
    assert session.tick == 120 and session.closed


def test_a_summary_session_of_a_layered_replay_is_stack_run(replay_stack):
    events = rotation_events(1, 40)
    ref = replay_stack.run(Replay(events, dt=0.5), 40, keep="summary")
    session = replay_stack.start(keep="summary", dt=0.5)
    for e in events:
        assert session.step(e) is None  # no command topic: nothing to send
    assert_same_result(session.result(), ref)
    last = session.last
    assert last.tick == 39 and last.time == 39 * 0.5 and last.command is None and last.chosen is None
    assert set(last.responsibility) == {"context", "psl-context"} and last.pose is None
    # psl-context runs every 5th tick: its latest message is from tick 35, and says so
    assert last.messages["psl-context/responsibility"].tick == 35
    session.close()


def test_a_session_can_be_read_on_while_it_runs_and_after_it_closed(replay_stack):
    events = rotation_events(1, 12)
    with replay_stack.start() as session:
        with pytest.raises(SessionError, match="no tick has been stepped yet"):
            session.last
        with pytest.raises(SessionError, match="no tick has been stepped yet"):
            session.result()
        for e in events[:5]:
            session.step(e)
        half = session.result()
        assert half.events.shape == (5, events.shape[1]) and half.summary.ticks == 5
        for e in events[5:]:
            session.step(e)
    assert session.closed and session.last.tick == 11
    assert_same_result(session.result(), replay_stack.run(Replay(events), 12))
    assert "closed" in repr(session) and "tick=12" in repr(session)


def test_a_closed_session_refuses_to_step(replay_stack):
    events = rotation_events(1, 5)
    sink = Closing()
    with replay_stack.start(sinks=[sink]) as session:
        session.step(events[0])
        session.step(events[1])
    assert (sink.started, sink.closed) == (1, 1)
    with pytest.raises(SessionError, match=r"cannot step: it is closed \(after 2 ticks\); start a new one"):
        session.step(events[2])
    session.close()  # closing again is fine, and does not close the sink again
    assert sink.closed == 1 and session.tick == 2


def test_a_later_session_or_run_supersedes_an_open_one(replay_stack):
    events = rotation_events(1, 6)
    sink = Closing()
    first = replay_stack.start(sinks=[sink])
    first.step(events[0])
    second = replay_stack.start()
    assert sink.closed == 1  # the first session's sinks were closed when it was superseded
    with pytest.raises(SessionError, match="superseded: a later stack.start"):
        first.step(events[1])
    assert first.last.tick == 0  # what it did stays readable
    second.step(events[0])
    replay_stack.run(Replay(events), 6)
    with pytest.raises(SessionError, match="superseded"):
        second.step(events[1])
    # a session dropped without close(): its sinks are closed when the next one starts
    dropped = Closing()
    replay_stack.start(sinks=[dropped]).step(events[0])
    assert dropped.closed == 0
    replay_stack.start().close()
    assert dropped.closed == 1


def test_bad_events_are_refused_and_the_session_steps_on(stack):
    world = FakeWorld(room(), seed=5)
    session = stack.start(layout=world.layout, dt=world.dt)
    event = world.reset(seed=0, start=START)
    cases = [
        (event[None, :], ValueError, r"a 1-D vector of 22 numbers \(the layout: v, omega, laser_0, \.\.\.\), "
                                     r"got shape \(1, 22\)"),
        (event[:21], ValueError, r"got shape \(21,\)"),
        (np.array([str(x) for x in event]), TypeError, "real numbers, got ndarray of dtype <U"),
        (event.astype(complex), TypeError, "dtype complex128"),
        ([0.0, None] * 11, TypeError, "dtype object"),
        (np.where(np.arange(22) == 3, np.nan, event), ValueError, "NaN or inf at index 3"),
        (np.full(22, np.inf), ValueError, r"at index 0, 1, 2, 3, 4, \.\.\."),
    ]
    for bad, kind, text in cases:
        with pytest.raises(kind, match=text):
            session.step(bad)
    with pytest.raises(ValueError, match=r"pose must be 3 finite numbers"):
        session.step(event, pose=(1.0, 2.0))
    with pytest.raises(ValueError, match="time must be a finite number"):
        session.step(event, time=float("nan"))
    assert session.tick == 0 and not session.closed  # nothing ran
    assert session.step(event.astype(np.float32).astype(float)).shape == (2,)
    assert session.step(np.round(event).astype(int)).shape == (2,)  # whole numbers are numbers too
    assert session.tick == 2
    session.close()



def test_without_a_layout_the_first_event_fixes_the_length(replay_stack):
    events = rotation_events(1, 3)
    with replay_stack.start() as session:
        session.step(events[0])
        with pytest.raises(ValueError, match=r"1-D vector of 2 numbers \(as long as the session's first event\), "
                                             r"got shape \(3,\)"):
            session.step(np.append(events[1], 0.0))
        session.step(events[1])


def test_a_bad_event_from_a_source_names_the_source():
    stack = Stack([ObservationLayer(ObservationParams(eps=0.3)), BayesianContextLayer()]).train(
        rotation_demonstrations())
    events = rotation_events(1, 10)
    events[4, 0] = np.nan
    with pytest.raises(LayerError, match=r"the source \(_Unchecked\) failed at tick 4: ValueError: the event holds NaN"):
        stack.run(_Unchecked(events), 10)


class _Unchecked(Replay):
    """A replay that does not check its events (as a source with a broken sensor)."""

    def __init__(self, events):
        super().__init__(np.nan_to_num(events))
        self.events = np.asarray(events, dtype=float)


def test_an_untrained_stack_cannot_start():
    sink = Closing()
    stack = Stack([ObservationLayer(ObservationParams(eps=0.3)), BayesianContextLayer()])
    with pytest.raises(SessionError, match=r"the stack has not been trained; call stack.train\(demonstrations\)"):
        stack.start(sinks=[sink])
    assert (sink.started, sink.closed) == (0, 0)
    # half trained by hand (Stack.train trains the whole stack): the error names the untrained nodes
    stack["observation"].train(stack.state("observation"), rotation_demonstrations())
    with pytest.raises(SessionError, match=r"not been trained \(untrained: 'context'\)"):
        stack.start()


def test_start_checks_its_arguments(replay_stack):
    with pytest.raises(ValueError, match="keep must be one of"):
        replay_stack.start(keep="most")
    with pytest.raises(ValueError, match="seed must be a non-negative int"):
        replay_stack.start(seed=-1)
    with pytest.raises(ValueError, match="dt must be a positive number"):
        replay_stack.start(dt=0)
    with pytest.raises(TypeError, match="layout must be an hpsl.robots.EventLayout"):
        replay_stack.start(layout=22)
    with pytest.raises(ValueError, match="laser_angles must be a 1-D array"):
        replay_stack.start(laser_angles=[[0.0]])
    with pytest.raises(TypeError, match="is not a sink"):
        replay_stack.start(sinks=[object()])


@attrs.frozen
class _NoParams:
    pass


class Broken(LayerBase):
    """Reads the matches; fails at tick 3."""

    params_type = _NoParams

    def __init__(self, name="broken"):
        super().__init__(None, name=name)

    @property
    def inputs(self):
        return (Topic("observation/match", ContextMatch),)

    @property
    def outputs(self):
        return (Topic("broken/out", Responsibility),)

    def step(self, state, tick, inputs):
        if tick == 3:
            raise ZeroDivisionError("bad arithmetic")
        return {"broken/out": Responsibility(tick=tick, source=self.name, contexts=(), lam=[])}


def test_a_failing_node_closes_the_session_and_keeps_the_last_good_tick():
    stack = Stack([ObservationLayer(ObservationParams(eps=0.3))], [Broken()], command_topic=None).train(
        rotation_demonstrations())
    sink = Closing()
    session = stack.start(sinks=[sink])
    events = rotation_events(1, 6)
    for e in events[:3]:
        session.step(e)
    with pytest.raises(LayerError, match=r"'broken' \(Broken\) failed at tick 3: ZeroDivisionError"):
        session.step(events[3])
    assert session.closed and sink.closed == 1
    assert session.last.tick == 2 and session.last.messages["robot/event"].tick == 2
    with pytest.raises(SessionError, match=r"it is failed at tick 3 \(LayerError: 'broken'"):
        session.step(events[4])


def test_same_seed_same_session(stack):
    a, _ = by_hand(stack, FakeWorld(room(), seed=5), 40, 7, START)
    b, _ = by_hand(stack, FakeWorld(room(), seed=5), 40, 7, START)
    assert_same_result(a.result(), b.result())
    assert isinstance(a, Session)
