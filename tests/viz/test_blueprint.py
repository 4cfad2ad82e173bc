"""The default rerun layout: which views it has, what each shows, and what a run records for them."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("rerun")

from hpsl.layers import BayesianContextLayer, ObservationLayer  # noqa: E402
from hpsl.modules import default_modules  # noqa: E402
from hpsl.stack import Stack  # noqa: E402
from hpsl.testing import record_demonstration  # noqa: E402
from hpsl.viz import RerunSink, default_blueprint  # noqa: E402
from hpsl.viz.colors import UNDECIDED_COLOR, BehaviorColors, module_color  # noqa: E402
from hpsl.viz.rerun_sink import PALETTE, wiring_graph  # noqa: E402
from hpsl.viz.rrd import read_recording  # noqa: E402
from hpsl.worlds import FakeWorld, room  # noqa: E402


def _views(node, path=()):
    """(container path, view class, name, origin, contents) of every view of a blueprint."""
    inner = getattr(node, "root_container", None) or node
    if hasattr(inner, "origin"):
        return [(path, type(inner).__name__, inner.name, inner.origin, inner.contents)]
    out = []
    for i, child in enumerate(getattr(inner, "contents", ()) or ()):
        out += _views(child, path + (i,))
    return out


def test_the_default_layout_explains_which_behavior_and_why():
    views = {name: (kind, origin, contents, where)
             for where, kind, name, origin, contents in _views(default_blueprint(("v", "omega")))}
    assert set(views) == {
        "Map: robot, heading, laser scan, path", "Context changes", "Wiring (data flows left to right)",
        "Which behavior (dominant context) and which module drives", "Responsibility λ per context",
        "Bottom-up match per context (the evidence for λ)", "Prediction error", "Trust",
        "Commands sent (arbiter)", "v, omega: observed, predicted", "Nearest laser range (m): observed, predicted"}
    assert views["Map: robot, heading, laser scan, path"][:2] == ("Spatial2DView", "/world")
    assert views["Wiring (data flows left to right)"][:2] == ("GraphView", "/stack/graph")
    assert views["Which behavior (dominant context) and which module drives"][:2] == ("StateTimelineView", "/state")
    # context changes only: the arbiter's choices (command/*/chosen) are not in this log
    assert views["Context changes"][:2] == ("TextLogView", "/responsibility")
    # λ and the match side by side (one container), each on its own [0, 1] axis
    lam, match = views["Responsibility λ per context"], views["Bottom-up match per context (the evidence for λ)"]
    assert lam[1] == "/responsibility" and match[1] == "/match" and lam[3][:-1] == match[3][:-1]
    # trust and error each on their own axis; the hypothesis index and the library size not shown
    assert views["Prediction error"][2] == "/prediction/error" and views["Trust"][2] == "/prediction/trust"
    shown = " ".join(f"{o} {c}" for _, o, c, _ in views.values())
    assert "hypothesis" not in shown and "/library" not in shown
    # a few chosen event dimensions, not all 22 observed and 22 predicted lines
    assert views["v, omega: observed, predicted"][2] == ["/event/v/**", "/event/omega/**"]


def test_the_command_dimensions_come_from_the_layout():
    (names,) = [name for _, kind, name, _, contents in _views(default_blueprint(("left", "right")))
                if contents == ["/event/left/**", "/event/right/**"]]
    assert names == "left, right: observed, predicted"


def test_the_wiring_graph_flows_left_to_right():
    from hpsl.experiments import apartment_stack

    nodes, labels, edges, xy = wiring_graph(apartment_stack().to_dot())
    column = dict(zip(nodes, xy[:, 0] / 200))
    assert column == {"robot": 0, "observation": 1, "fallback": 1, "context": 2, "recognition": 2, "inverse": 2,
                      "forward": 2, "seek": 3, "arbiter": 4}
    assert labels == nodes and ("context", "observation") in edges and ("arbiter", "robot") in edges


def wander(event, tick):
    return np.array([0.3, 0.8 if event[10:14].min() < 1.2 else 0.0])


def circle(event, tick):
    return np.array([0.2, 0.5])


def test_a_run_records_what_the_views_show(tmp_path):
    demos = [record_demonstration(FakeWorld(room(), seed=1), wander, 120, "wander", seed=1, start=(1.5, 2.0, 0.0)),
             record_demonstration(FakeWorld(room(), seed=2), circle, 120, "circle", seed=2, start=(4.0, 1.2, 1.57))]
    stack = Stack([ObservationLayer(), BayesianContextLayer()], default_modules()).train(demos)
    path = tmp_path / "run.rrd"
    result = stack.run(FakeWorld(room(), seed=4), 60, seed=0, start=(1.6, 2.1, 0.1), sinks=[RerunSink(path)])
    rec = read_recording(path)
    assert rec.blueprints == 1
    assert rec.values("__properties", "RecordingInfo:name") == [(-1, ["run"])]  # named, not a bare id
    # one fixed colour per behavior, the same in the λ and the match views
    for i, context in enumerate(("wander", "circle")):
        for entity in (f"responsibility/context/{context}", f"match/observation/{context}"):
            ((tick, (color,)),) = rec.values(entity, "SeriesLines:colors")
            r, g, b = PALETTE[i]
            assert tick == -1 and color == (r << 24) | (g << 16) | (b << 8) | 255
            assert rec.values(entity, "SeriesLines:names") == [(-1, [context])]
    # the dominant context and the driving module as state lanes, one row per change
    states = rec.values("state/context", "StateChange:state")
    dominant = result.dominant("context")
    assert [t for t, _ in states] == [0] + [t for t in range(1, 60) if dominant[t] != dominant[t - 1]]
    assert states[-1][1] == [dominant[-1]]
    assert {s[0] for _, s in rec.values("state/driving", "StateChange:state")} <= {"inverse", "fallback"}
    # the state lanes in the same fixed colours: a behavior's lane colour is its λ line's
    packed = [(r << 24) | (g << 16) | (b << 8) | 255 for r, g, b in (*PALETTE[:2], UNDECIDED_COLOR)]
    assert rec.values("state/context", "StateConfiguration:values") == [(-1, ["wander", "circle", "undecided"])]
    assert rec.values("state/context", "StateConfiguration:colors") == [(-1, packed)]
    ((_, modules),) = rec.values("state/driving", "StateConfiguration:values")
    ((_, colors),) = rec.values("state/driving", "StateConfiguration:colors")
    assert set(modules) == {s[0] for _, s in rec.values("state/driving", "StateChange:state")}
    assert colors == [(r << 24) | (g << 16) | (b << 8) | 255 for r, g, b in map(module_color, modules)]
    # the nearest laser range, observed and predicted
    ticks, nearest = rec.scalars("laser/nearest/observed")
    np.testing.assert_allclose(nearest, result.events[:, 2:].min(axis=1))
    assert len(rec.scalars("laser/nearest/predicted")[0]) > 0
    # the wiring as graph nodes and directed edges
    ((_, nodes),) = rec.values("stack/graph", "GraphNodes:node_ids")
    assert nodes == list(stack.wiring.order)


def test_each_behavior_keeps_the_colour_it_was_given_first():
    colors = BehaviorColors(["ToTV", "Wake"])
    assert [colors(n) for n in ("Wake", "ToKitchen", "ToTV")] == [PALETTE[1], PALETTE[2], PALETTE[0]]
    assert colors.names == ("ToTV", "Wake", "ToKitchen") and "Serve" not in colors
    eleven = BehaviorColors(str(k) for k in range(11))
    assert eleven("10") == PALETTE[0]  # the palette repeats after ten behaviors
    assert module_color("fallback") != module_color("inverse") == module_color("nearest")
