"""Stack: composing, training, running on the fake world, swapping, failures."""

from __future__ import annotations

import attrs
import numpy as np
import pytest

from hpsl.bus import LayerError, MessageRecorder, Topic, WiringError, WiringTypeError, messages_equal
from hpsl.layers import (BayesianContextLayer, ContextMatch, LayerBase, ObservationLayer, ObservationParams,
                         PSLContextLayer, Responsibility, RobotEvent)
from hpsl.modules import default_modules
from hpsl.stack import Replay, Stack
from hpsl.testing import record_demonstration, rotation_demonstrations, rotation_events
from hpsl.worlds import FakeWorld, room


WANDER_START, SPIN_START = (1.5, 2.0, 0.0), (4.5, 1.5, 1.5)


def wander(event, tick):
    ahead = event[2 + 8:2 + 12].min()  # the middle beams of 20 over 270 degrees
    return np.array([0.3, 0.8 if ahead < 1.2 else 0.0])


def spin(event, tick):
    return np.array([0.0, 0.8])


@pytest.fixture(scope="module")
def demos():
    return [record_demonstration(FakeWorld(room(), seed=1), wander, 150, "wander", seed=1, start=WANDER_START),
            record_demonstration(FakeWorld(room(), seed=2), spin, 80, "spin", seed=2, start=SPIN_START)]


def two_layer():
    return Stack([ObservationLayer(), BayesianContextLayer()], default_modules())


def test_composes_in_one_line_and_wires_the_hierarchy():
    stack = two_layer()
    assert stack.wiring.order == ("robot", "observation", "context", "inverse", "seek", "fallback", "arbiter",
                                  "forward")
    obs = stack["observation"]
    assert [(i.topic.name, i.delayed) for i in obs.inputs] == [("robot/event", False), ("context/responsibility", True)]
    assert [(i.topic.name, i.delayed) for i in stack["context"].inputs] == [("observation/match", False)]
    assert [(i.topic.name, i.delayed) for i in stack.source.inputs] == [("arbiter/command", True)]
    dot = stack.to_dot()
    assert '"context" -> "observation" [label="context/responsibility (t-1)", style=dashed];' in dot
    assert '"arbiter" -> "robot" [label="arbiter/command (t-1)", style=dashed];' in dot


def test_runs_closed_loop_on_the_fake_world(demos):
    stack = two_layer().train(demos)
    recorder = MessageRecorder()
    result = stack.run(FakeWorld(room(), seed=5), 120, sinks=[recorder], seed=3, start=(1.6, 2.1, 0.1))
    assert result.events.shape == (120, 22) and result.commands.shape == (120, 2)
    assert result.poses.shape == (120, 3)
    assert result.responsibility["context"].shape == (120, 2)
    np.testing.assert_allclose(result.responsibility["context"].sum(axis=1), 1.0)
    assert result.contexts["context"] == ("wander", "spin")
    # the command decided at tick t is the action part of the event at t+1 (clipped by the robot)
    sent = np.array([m.command for m in recorder["arbiter/command"]])
    np.testing.assert_allclose(result.events[1:, :2], np.clip(sent[:-1], [-0.8, -1.2], [0.8, 1.2]), atol=1e-12)
    for topic in ("robot/event", "robot/pose", "robot/scan", "observation/prediction", "observation/match",
                  "context/responsibility", "inverse/command", "fallback/command", "arbiter/command",
                  "forward/expected"):
        assert len(recorder[topic]) == 120, topic
    # started near the wander demonstration's start, the robot recognises and reproduces it
    chosen = [m.chosen for m in recorder["arbiter/command"]]
    assert chosen.count("inverse") == 120
    # tick 0: no evidence yet, all contexts weigh the same (a tie is no decision)
    assert result.dominant("context") == ["undecided"] + ["wander"] * 119
    assert result.bumps == 0
    assert np.linalg.norm(result.poses[-1, :2] - result.poses[0, :2]) > 1.5
    # started where spinning was shown, it spins: context "spin", little travel
    spun = stack.run(FakeWorld(room(), seed=5), 60, seed=3, start=SPIN_START)
    assert spun.dominant("context")[10:] == ["spin"] * 50


def test_same_seed_same_run(demos):
    a = two_layer().train(demos).run(FakeWorld(room(), seed=5), 60, seed=3)
    b = two_layer().train(demos).run(FakeWorld(room(), seed=5), 60, seed=3)
    np.testing.assert_array_equal(a.events, b.events)
    np.testing.assert_array_equal(a.responsibility["context"], b.responsibility["context"])


def test_reset_and_snapshot(demos):
    stack = two_layer().train(demos)
    before = stack.snapshot()
    stack.run(FakeWorld(room(), seed=5), 30, seed=0)
    assert not messages_equal(stack.snapshot()["observation"], before["observation"])
    stack.reset()
    after = stack.snapshot()
    assert messages_equal(after["observation"], before["observation"])
    assert messages_equal(after["context"], before["context"])


def test_replace_swaps_one_layer_in_one_line(demos):
    stack = two_layer()
    swapped = stack.replace("context", PSLContextLayer())
    assert type(swapped.layers[1]) is PSLContextLayer and swapped.layers[1].name == "psl-context"
    assert [i.topic.name for i in swapped["observation"].inputs] == ["robot/event", "psl-context/responsibility"]
    result = swapped.train(demos).run(FakeWorld(room(), seed=5), 40, seed=0)
    assert result.responsibility["psl-context"].shape == (40, 2)
    discrete = stack.replace("observation", ObservationLayer(ObservationParams(learner="discrete")))
    assert discrete.train(demos).run(FakeWorld(room(), seed=5), 20).events.shape == (20, 22)
    with pytest.raises(KeyError, match="no layer or module named 'nothing'"):
        stack.replace("nothing", PSLContextLayer())


def test_three_and_four_layer_stacks_compose_and_run(demos):
    stack = Stack([ObservationLayer(), BayesianContextLayer(), PSLContextLayer(period=5),
                   PSLContextLayer(name="psl-context-2", period=20)], default_modules()).train(demos)
    assert [i.topic.name for i in stack["context"].inputs] == ["observation/match", "psl-context/responsibility"]
    assert [(i.topic.name, i.delayed) for i in stack["psl-context"].inputs] == [
        ("context/responsibility", False), ("psl-context-2/responsibility", True)]
    result = stack.run(FakeWorld(room(), seed=5), 60, seed=0)
    assert set(result.responsibility) == {"context", "psl-context", "psl-context-2"}


def test_periods_are_validated(demos):
    with pytest.raises(WiringError, match="'psl-context-2' runs every 7 ticks .* runs every 5"):
        Stack([ObservationLayer(), BayesianContextLayer(), PSLContextLayer(period=5),
               PSLContextLayer(name="psl-context-2", period=7)])


def test_a_bayesian_layer_cannot_sit_over_a_context_layer():
    with pytest.raises(TypeError, match="must sit directly over the observation layer"):
        Stack([ObservationLayer(), PSLContextLayer(), BayesianContextLayer(name="top")])


@pytest.mark.parametrize("layers, text", [
    # directly over the robot: the source's RobotEvent is no match
    (lambda: [PSLContextLayer()], r"'psl-context' \(PSLContextLayer\) reads ContextMatch or Responsibility .* "
                                  r"'robot/event' carries 'RobotEvent'"),
    (lambda: [BayesianContextLayer()], r"'context' \(BayesianContextLayer\) reads ContextMatch .* 'RobotEvent'"),
])
def test_a_context_layer_over_anything_but_matches_or_responsibilities_is_refused(layers, text):
    with pytest.raises(WiringTypeError, match=text):
        Stack(layers())


def test_a_context_layer_declares_the_class_it_reads():
    stack = Stack([ObservationLayer(), BayesianContextLayer()])
    (below,) = stack["context"].inputs
    assert below.topic == Topic("observation/match", ContextMatch)
    # a hand-wired layer over a topic of another class fails in build_wiring, not at tick 0
    layer = PSLContextLayer()
    layer.below = Topic("robot/event", RobotEvent)
    with pytest.raises(WiringTypeError, match="carries 'RobotEvent'"):
        layer.inputs


def test_the_psl_context_layer_refuses_a_message_it_cannot_read(demos):
    stack = Stack([ObservationLayer(), PSLContextLayer()]).train(demos)
    layer, state = stack["psl-context"], stack.state("psl-context")
    event = RobotEvent(tick=0, source="robot", event=np.zeros(3), time=0.0)
    with pytest.raises(TypeError, match="got RobotEvent"):
        layer.step(state, 0, {"observation/match": event})
    # no message yet is not an error: the prior carries on
    out = layer.step(state, 0, {"observation/match": None})
    assert np.isclose(out["psl-context/responsibility"].lam.sum(), 1.0)


@pytest.mark.parametrize("layer", [BayesianContextLayer(period=3), PSLContextLayer(period=2)])
def test_a_context_layer_over_the_matches_must_run_every_tick(layer):
    with pytest.raises(WiringError, match=r"must run every tick \(period=1\), got period="):
        Stack([ObservationLayer(), layer])
    # higher up a coarser period is fine
    Stack([ObservationLayer(), BayesianContextLayer(), PSLContextLayer(period=6)])


def test_duplicate_layer_names_are_refused():
    with pytest.raises(WiringError, match="two nodes are named 'psl-context'"):
        Stack([ObservationLayer(), PSLContextLayer(), PSLContextLayer()])


def test_modules_need_their_command_topic():
    with pytest.raises(WiringError, match="'arbiter/command'"):
        Stack([ObservationLayer()], default_modules()[:1])


@attrs.frozen
class NoParams:
    pass


class Broken(LayerBase):
    """Reads the matches; fails or misbehaves at a chosen tick."""

    params_type = NoParams

    def __init__(self, how, name="broken"):
        super().__init__(None, name=name)
        self.how = how

    @property
    def inputs(self):
        return (Topic("observation/match", ContextMatch),)

    @property
    def outputs(self):
        return (Topic("broken/out", Responsibility),)

    def step(self, state, tick, inputs):
        if tick == 3:
            if self.how == "raise":
                raise ZeroDivisionError("bad arithmetic")
            if self.how == "undeclared":
                return {"elsewhere": None}
            if self.how == "type":
                return {"broken/out": RobotEvent(tick=tick, source=self.name, event=[0.0], time=0.0)}
            if self.how == "tick":
                return {"broken/out": Responsibility(tick=0, source=self.name, contexts=(), lam=[])}
        return {"broken/out": Responsibility(tick=tick, source=self.name, contexts=(), lam=[])}


@pytest.mark.parametrize("how, text", [
    ("raise", r"'broken' \(Broken\) failed at tick 3: ZeroDivisionError: bad arithmetic"),
    ("undeclared", r"'broken' published on 'elsewhere', which it did not declare"),
    ("type", r"'broken': topic 'broken/out' carries Responsibility, got RobotEvent"),
    ("tick", r"'broken' published .* must carry tick=3 and source='broken'"),
])
def test_a_failing_layer_stops_the_run_with_its_name(how, text):
    demos = rotation_demonstrations()
    stack = Stack([ObservationLayer(ObservationParams(eps=0.3))], [Broken(how)], command_topic=None).train(demos)
    recorder = MessageRecorder()
    with pytest.raises(LayerError, match=text):
        stack.run(Replay(rotation_events(1, 10)), 10, sinks=[recorder])
    assert len(recorder["observation/prediction"]) == 4  # ticks 0..3 ran up to the failure


def test_replay_source_and_its_limits():
    demos = rotation_demonstrations()
    stack = Stack([ObservationLayer(ObservationParams(eps=0.3)), BayesianContextLayer()]).train(demos)
    assert stack.command_topic is None
    with pytest.raises(ValueError, match="fewer than ticks=11"):
        stack.run(Replay(rotation_events(1, 10)), 11)
    with pytest.raises(ValueError, match="non-empty"):
        Replay(np.zeros((0, 2)))
    with pytest.raises(ValueError, match="NaN"):
        Replay([[np.nan, 0.0]])
    with pytest.raises(ValueError, match="ticks must be a positive int"):
        stack.run(Replay(rotation_events(1, 10)), 0)


def test_train_needs_labelled_demonstrations():
    stack = Stack([ObservationLayer(ObservationParams(eps=0.3)), BayesianContextLayer()])
    with pytest.raises(ValueError, match="at least one demonstration"):
        stack.train([])

    @attrs.frozen
    class Unlabelled:
        events: np.ndarray
        label: str = ""

    with pytest.raises(ValueError, match="training 'observation' failed: demonstration #0 has no .label"):
        stack.train([Unlabelled(np.zeros((5, 2)))])


def test_running_untrained_is_a_clear_error():
    from hpsl.session import SessionError

    stack = Stack([ObservationLayer(ObservationParams(eps=0.3))])
    recorder = MessageRecorder()
    with pytest.raises(SessionError, match=r"the stack has not been trained; call stack.train\(demonstrations\) first"):
        stack.run(Replay(rotation_events(1, 5)), 5, sinks=[recorder])
    assert recorder.messages == {}  # refused before the first tick


def test_from_spec_builds_through_the_registry(demos):
    stack = Stack.from_spec({"layers": ["observation", "bayesian-context",
                                        {"type": "psl-context", "period": 10, "params": {"bias": 0.2}}],
                             "modules": "default", "seed": 4})
    assert [type(n).__name__ for n in stack.layers] == ["ObservationLayer", "BayesianContextLayer", "PSLContextLayer"]
    assert stack["psl-context"].period == 10 and stack["psl-context"].params.bias == 0.2
    assert [n.name for n in stack.modules] == ["inverse", "seek", "fallback", "arbiter", "forward"]
    assert stack.train(demos).run(FakeWorld(room(), seed=5), 20).commands.shape == (20, 2)
    explicit = Stack.from_spec({"layers": ["observation"],
                                "modules": [{"type": "psl-inverse", "params": {"limits": [0.5, 1.0]}},
                                            "reactive-fallback", {"type": "trust-arbiter", "params": {"threshold": 0.2}}]})
    assert explicit["arbiter"].params.threshold == 0.2
    with pytest.raises(ValueError, match="unknown stack spec keys: \\['layer'\\]"):
        Stack.from_spec({"layers": [], "layer": []})
    with pytest.raises(KeyError, match="no layer named 'nope'"):
        Stack.from_spec({"layers": ["nope"]})
    with pytest.raises(ValueError, match="layers\\[0\\]: expected a registered name"):
        Stack.from_spec({"layers": [42]})


def test_runs_on_the_dart_world_too(demos):
    pytest.importorskip("dartpy")
    from hpsl.worlds.dart import DartWorld

    stack = two_layer().train(demos)  # demonstrated in the fake world, reproduced in DART
    result = stack.run(DartWorld(room(), seed=3), 100, seed=0, start=(1.6, 2.1, 0.05))
    assert result.dominant("context") == ["undecided"] + ["wander"] * 99
    assert result.bumps == 0
    assert np.linalg.norm(result.poses[-1, :2] - result.poses[0, :2]) > 1.2


def test_save_and_load_a_trained_stack(demos, tmp_path):
    from hpsl.errors import FileFormatError
    from hpsl.modules import NearestNeighbourInverse

    stack = Stack([ObservationLayer(), BayesianContextLayer(), PSLContextLayer(period=5)],
                  [NearestNeighbourInverse(), *default_modules()[1:]]).train(demos * 2)
    path = tmp_path / "stack.npz"
    stack.save(path)
    loaded = Stack.load(path)
    assert loaded.wiring.order == stack.wiring.order
    assert messages_equal(loaded.snapshot(), stack.snapshot())
    a = stack.run(FakeWorld(room(), seed=5), 50, seed=1, start=(1.6, 2.1, 0.1))
    b = loaded.run(FakeWorld(room(), seed=5), 50, seed=1, start=(1.6, 2.1, 0.1))
    np.testing.assert_array_equal(a.events, b.events)
    np.testing.assert_array_equal(a.responsibility["psl-context"], b.responsibility["psl-context"])
    # the discrete observation learner round-trips too
    discrete = Stack([ObservationLayer(ObservationParams(learner="discrete", eps=0.3)), BayesianContextLayer()])
    discrete.train(rotation_demonstrations()).save(tmp_path / "discrete.npz")
    again = Stack.load(tmp_path / "discrete.npz")
    events = rotation_events(1, 20)
    np.testing.assert_array_equal(discrete.run(Replay(events), 20).responsibility["context"],
                                  again.run(Replay(events), 20).responsibility["context"])
    # broken files and unregistered parts are clear errors
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(path.read_bytes()[:500])
    with pytest.raises(FileFormatError):
        Stack.load(truncated)
    with pytest.raises(KeyError, match="is not a registered module"):
        Stack([ObservationLayer(ObservationParams(eps=0.3))], [Broken("raise")], command_topic=None).save(
            tmp_path / "x.npz")


def test_a_failing_source_or_sink_start_is_reported():
    demos = rotation_demonstrations()
    stack = Stack([ObservationLayer(ObservationParams(eps=0.3)), BayesianContextLayer()]).train(demos)

    class Stalling(Replay):
        def step(self, command):
            if self._t == 4:
                raise RuntimeError("motor driver fault")
            return super().step(command)

    with pytest.raises(LayerError, match=r"the source \(Stalling\) failed at tick 5: RuntimeError: motor driver fault"):
        stack.run(Stalling(rotation_events(1, 10)), 10)

    class BadStart(MessageRecorder):
        def start(self, info):
            raise OSError("no display")

    sink = BadStart()
    with pytest.warns(RuntimeWarning, match="sink BadStart failed .*no display"):
        stack.run(Replay(rotation_events(1, 10)), 10, sinks=[sink])
    assert sink.messages == {}


def test_summary_mode_keeps_the_summary_of_the_full_run(demos):
    from hpsl.layers.messages import dominant_context
    from hpsl.worlds import apartment

    stack = two_layer().train(demos)
    full = stack.run(FakeWorld(room(), seed=5), 90, seed=3, start=WANDER_START)
    short = stack.run(FakeWorld(room(), seed=5), 90, seed=3, start=WANDER_START, keep="summary")
    assert short.events is None and short.poses is None and short.trust is None and short.responsibility == {}
    a, b = full.summary, short.summary
    assert (a.ticks, a.bumps, a.coverage, a.regions, a.dominant) == (b.ticks, b.bumps, b.coverage, b.regions, b.dominant)
    np.testing.assert_array_equal(a.path, b.path)
    # the summary agrees with the per-tick arrays of keep="all"
    assert a.ticks == 90 and a.bumps == full.bumps
    assert a.coverage == np.mean(full.trust > 0)
    assert a.mean_trust == pytest.approx(full.trust.mean(), abs=1e-12)
    assert a.travelled == pytest.approx(np.linalg.norm(np.diff(full.poses[:, :2], axis=0), axis=1).sum(), abs=1e-9)
    np.testing.assert_array_equal(a.first_pose, full.poses[0])
    np.testing.assert_array_equal(a.last_pose, full.poses[-1])
    np.testing.assert_array_equal(a.path, full.poses[list(range(0, 90, 20)) + [89]])
    assert short.dominant("context") == full.dominant("context")
    expanded = [c for c, _first, n in a.dominant["context"] for _ in range(n)]
    assert expanded == [dominant_context(full.contexts["context"], lam) for lam in full.responsibility["context"]]
    from collections import Counter
    assert a.most_dominant("context") == Counter(full.dominant("context")).most_common(1)[0][0]
    regions = [room().region_at(x, y) for x, y, _ in full.poses]
    assert [r for r, _first, n in a.regions for _ in range(n)] == regions
    assert a.end_region() == regions[-1]
    # a world with named areas: the regions the robot passes, in order
    world = FakeWorld(apartment(), seed=1)
    apt = stack.run(world, 60, seed=0, start="4", keep="summary").summary
    assert apt.visited()[0] == "4" and apt.regions[0][1] == 0
    assert sum(n for _r, _first, n in apt.regions) == 60
    with pytest.raises(ValueError, match="keep must be one of"):
        stack.run(FakeWorld(room(), seed=5), 10, keep="some")


def test_summary_mode_of_a_replay_has_no_poses_or_regions():
    stack = Stack([ObservationLayer(ObservationParams(learner="discrete", eps=0.3)), BayesianContextLayer()])
    res = stack.train(rotation_demonstrations()).run(Replay(rotation_events(1, 40)), 40, keep="summary")
    s = res.summary
    assert s.ticks == 40 and s.path is None and s.first_pose is None and s.regions == () and s.travelled == 0.0
    assert sum(n for _c, _first, n in s.dominant[stack.layers[1].name]) == 40


def test_summary_path_is_thinned_to_a_bounded_size(demos, monkeypatch):
    import hpsl.session

    monkeypatch.setattr(hpsl.session, "SUMMARY_PATH_POINTS", 4)
    stack = two_layer().train(demos)
    full = stack.run(FakeWorld(room(), seed=5), 200, seed=3, start=WANDER_START)
    s = full.summary
    assert s.path_every == 80 and len(s.path) <= 4  # 20 -> 40 -> 80 as the path filled up
    ticks = list(range(0, 200, s.path_every)) + [199]
    np.testing.assert_array_equal(s.path, full.poses[ticks])


def test_an_untrained_stack_saves_and_loads(tmp_path):
    """A stack saved before training loads back untrained; a file marked untrained whose
    node claims other metadata than a fresh node's is refused."""
    from hpsl.errors import FileFormatError
    from hpsl.experiments import apartment_stack
    from hpsl.psl._io import load_arrays, save_arrays
    from hpsl.stack import _STACK_KIND, _STACK_VERSION

    path = tmp_path / "untrained.npz"
    apartment_stack().save(path)
    loaded = Stack.load(path)
    assert [n.name for n in loaded.nodes] == [n.name for n in apartment_stack().nodes]
    assert loaded._states["observation"].trained is False
    meta, arrays = load_arrays(path, _STACK_KIND, (_STACK_VERSION,))
    assert meta["nodes"]["observation"]["meta"] == {"learner": "fuzzy"}
    meta["nodes"]["observation"]["meta"] = {"learner": "discrete"}
    save_arrays(tmp_path / "bad.npz", _STACK_KIND, _STACK_VERSION, meta, arrays)
    with pytest.raises(FileFormatError, match="untrained"):
        Stack.load(tmp_path / "bad.npz")
