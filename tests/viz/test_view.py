"""``hpsl view``: saved demonstrations as one rerun recording."""

from __future__ import annotations

import numpy as np
import pytest

from hpsl import cli
from hpsl.demos import Demonstration, save_demonstrations
from hpsl.robots.base import EventLayout

pytest.importorskip("rerun")
from hpsl.viz.rrd import read_recording  # noqa: E402

LAYOUT = EventLayout(names=("v", "omega", "laser_0", "laser_1", "laser_2", "bump"),
                     units=("m/s", "rad/s", "m", "m", "m", "1"), n_action=2, eps=(0.1, 0.1, 0.8, 0.8, 0.8, 0.5))


def _demos():
    rng = np.random.default_rng(3)
    a = rng.uniform(0.1, 3.0, size=(30, 6))
    b = rng.uniform(0.1, 3.0, size=(12, 6))
    return [Demonstration("ToTV", a, LAYOUT, 20.0, step_labels=["ToTV"] * 10 + ["Wake"] * 20),
            Demonstration("Serve", b, LAYOUT, 10.0)]


def test_view_writes_one_recording_with_every_episode(tmp_path, capsys):
    demos = _demos()
    save_demonstrations(tmp_path / "d.npz", demos)
    rrd = tmp_path / "out" / "d.rrd"
    assert cli.main(["view", str(tmp_path / "d.npz"), "--rerun", "save", str(rrd)]) == 0
    assert f"wrote {rrd}" in capsys.readouterr().out
    rec = read_recording(rrd)
    assert {"tick", "sim_time", "frame"} <= rec.timelines and rec.blueprints >= 1
    ticks, v = rec.scalars("command/v")  # the episodes one after another on the tick timeline
    assert ticks.tolist() == list(range(42))
    assert np.array_equal(v, np.concatenate([demos[0].events[:, 0], demos[1].events[:, 0]]))
    _, bump = rec.scalars("observation/bump")
    assert np.array_equal(bump, np.concatenate([d.events[:, 5] for d in demos]))
    _, nearest = rec.scalars("laser/nearest")
    assert np.array_equal(nearest, np.concatenate([d.events[:, 2:5].min(axis=1) for d in demos]))
    beams = rec.values("laser/beams", "BarChart:values")
    assert len(beams) == 42 and np.array_equal(beams[31][1][0]["buffer"], demos[1].events[1, 2:5])
    assert [(t, s[0]) for t, s in rec.values("episode/label", "StateChange:state")] == [(0, "0: ToTV"), (30, "1: Serve")]
    assert [(t, s[0]) for t, s in rec.values("episode/step", "StateChange:state")] == [
        (0, "ToTV"), (10, "Wake"), (30, "(no step labels)")]
    texts = rec.texts("episode/log")
    assert [t for t, _ in texts] == [0, 30] and "episode 1: Serve" in texts[1][1] and "12 steps at 10 Hz" in texts[1][1]


@pytest.mark.parametrize("rerun, message", [
    (["save"], "--rerun takes spawn, FILE.rrd or save FILE.rrd"),
    (["save", "a.rrd", "b.rrd"], "--rerun takes spawn"),
    (["out.txt"], "name an .rrd file"),
])
def test_bad_targets_are_one_error_line(tmp_path, capsys, rerun, message):
    save_demonstrations(tmp_path / "d.npz", _demos())
    assert cli.main(["view", str(tmp_path / "d.npz"), "--rerun", *rerun]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("hpsl: error:") and message in err[0]


def test_a_missing_or_foreign_file_is_one_error_line(tmp_path, capsys):
    assert cli.main(["view", str(tmp_path / "nope.npz"), "--rerun", str(tmp_path / "x.rrd")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nope.npz" in err[0]
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    assert cli.main(["view", str(tmp_path / "bad.npz"), "--rerun", str(tmp_path / "x.rrd")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("hpsl: error:") and "bad.npz" in err[0]
    assert not (tmp_path / "x.rrd").exists()  # nothing written for a bad input


def _posed():
    """Two demonstrations with poses in the room (one without), as the teacher records them."""
    demos = _demos()
    t = np.arange(30)
    poses = np.column_stack([1.0 + 0.05 * t, 2.0 + 0.01 * t, 0.1 * t])
    return [Demonstration("ToTV", demos[0].events, LAYOUT, 20.0, step_labels=demos[0].step_labels, poses=poses,
                          timestamps=t * 0.05, world="room", start="middle", start_pose=tuple(poses[0]), seed=4),
            demos[1],
            Demonstration("Serve", demos[1].events[:5], LAYOUT, 10.0, poses=np.ones((5, 3)), world="room")]


def _packed(rgb):
    r, g, b = rgb[:3]
    return (r << 24) | (g << 16) | (b << 8) | (rgb[3] if len(rgb) > 3 else 255)


def test_view_draws_each_episodes_path_on_the_map_in_its_behaviors_colour(tmp_path):
    from hpsl.viz.colors import PALETTE, UNDECIDED_COLOR

    demos = _posed()
    save_demonstrations(tmp_path / "d.npz", demos)
    rrd = tmp_path / "d.rrd"
    assert cli.main(["view", str(tmp_path / "d.npz"), "--rerun", str(rrd)]) == 0
    rec = read_recording(rrd)
    # the map of the room the demonstrations name (its walls), every path (static), coloured by behavior
    ((_, walls),) = rec.values("world/map/boxes", "LineStrips2D:strips")
    assert len(walls) == 4
    ((_, paths),) = rec.strips("world/paths")
    assert len(paths) == 2 and np.array_equal(paths[0], demos[0].poses[:, :2].astype(np.float32))  # rerun: float32
    serve, totv = PALETTE[1], PALETTE[0]  # ToTV met first, then Serve (Wake: a step label)
    assert rec.values("world/paths", "LineStrips2D:colors") == [(-1, [_packed((*totv, 110)), _packed((*serve, 110))])]
    # the current episode's path and start at its first tick, the robot at every step of it
    assert [t for t, _ in rec.strips("world/path")] == [0, 42]
    robot = rec.points("world/robot")
    assert [t for t, _ in robot] == list(range(30)) + list(range(42, 47))
    assert np.array_equal(robot[29][1], demos[0].poses[29:30, :2].astype(np.float32))
    assert rec.values("world/start", "Points2D:labels") == [(0, ["start middle"]), (42, ["start"])]
    # the episode and step lanes in the behaviors' colours (an episode "2: Serve" in Serve's)
    assert rec.values("episode/label", "StateConfiguration:values") == [(-1, ["0: ToTV", "1: Serve", "2: Serve"])]
    assert rec.values("episode/label", "StateConfiguration:colors") == [(-1, [_packed(totv), _packed(serve),
                                                                               _packed(serve)])]
    assert rec.values("episode/step", "StateConfiguration:values") == [(-1, ["ToTV", "Serve", "Wake",
                                                                             "(no step labels)"])]
    assert rec.values("episode/step", "StateConfiguration:colors")[0][1][-1] == _packed(UNDECIDED_COLOR)
    # the world, start and seed in the episode's line
    texts = rec.texts("episode/log")
    assert "in room, from middle, seed 4" in texts[0][1] and "in room" in texts[2][1]


def test_the_layout_has_the_map_only_for_demonstrations_with_poses():
    from hpsl.viz.view import demonstrations_blueprint

    def views(node):
        inner = getattr(node, "root_container", None) or node
        if hasattr(inner, "origin"):
            return [(type(inner).__name__, inner.origin)]
        return [v for child in getattr(inner, "contents", ()) or () for v in views(child)]

    with_map = views(demonstrations_blueprint(True, True, True))
    assert ("Spatial2DView", "/world") in with_map and ("TextLogView", "/episode/log") in with_map
    assert not any(kind == "Spatial2DView" for kind, _ in views(demonstrations_blueprint(True, True)))


def test_view_takes_the_map_from_world_and_names_a_bad_one(tmp_path, capsys):
    from hpsl.viz.view import map_world
    from hpsl.worlds import apartment, room

    demos = _posed()
    assert map_world(demos).name == "room" and map_world(demos, "apartment").name == "apartment"
    room().save(tmp_path / "mine.json")
    assert map_world(demos, tmp_path / "mine.json") == room()
    assert map_world([demos[1]]) is None  # no world recorded: paths without a map
    assert map_world([demos[0], attrs_evolve(demos[2], world="apartment")]) is None  # two worlds: which one?
    save_demonstrations(tmp_path / "d.npz", demos)
    assert cli.main(["view", str(tmp_path / "d.npz"), "--world", "apartment", "--rerun", str(tmp_path / "a.rrd")]) == 0
    rec = read_recording(tmp_path / "a.rrd")
    ((_, areas),) = rec.values("world/map/areas", "Boxes2D:labels")
    assert len(areas) == len(apartment().regions)
    capsys.readouterr()
    assert cli.main(["view", str(tmp_path / "d.npz"), "--world", str(tmp_path / "nope.json"),
                     "--rerun", str(tmp_path / "b.rrd")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("hpsl: error:") and "nope.json" in err[0]
    assert not (tmp_path / "b.rrd").exists()


def attrs_evolve(demo, **changes):
    import attrs

    return attrs.evolve(demo, **changes)
