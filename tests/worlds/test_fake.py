"""FakeWorld: stops at walls, exact laser, seeded noise, the Environment interface."""

import math

import numpy as np
import pytest

from hpsl.robots import Environment, KheperaLike, KompaiLike
from hpsl.worlds import Box, FakeWorld, room


def test_fake_world_is_an_environment_with_kompai_layout():
    w = FakeWorld(room(), seed=0)
    assert isinstance(w, Environment)
    assert w.dt == 0.05
    assert w.layout.dim == 22 and w.layout.n_action == 2
    assert w.layout.names[:3] == ("v", "omega", "laser_0")
    assert w.laser_angles.shape == (20,)
    assert w.laser_angles[0] == pytest.approx(-math.radians(135) + math.radians(270) / 40)


def test_reset_returns_zero_action_and_first_observation():
    w = FakeWorld(room(), seed=0)
    e = w.reset(start=(1.0, 2.0, 0.0))
    assert e.shape == (22,)
    assert np.all(e[:2] == 0)
    assert w.time == 0.0 and not w.bumped


def test_robot_stops_at_wall_and_never_passes_it():
    w = FakeWorld(room(6.0, 4.0), seed=0)
    w.reset(start=(1.0, 2.0, 0.0))
    bumped = False
    for _ in range(300):  # 15 s at 0.5 m/s would be 7.5 m: far past the east wall at 6 m
        e = w.step([0.5, 0.0])
        bumped |= w.bumped
        assert w.pose[0] <= 6.0 - 0.3 + 1e-9
    assert bumped and w.bumped
    assert w.pose[0] == pytest.approx(6.0 - 0.3, abs=0.026)  # within one 0.01 s substep
    assert e[0] == 0.5  # the event records the command, even when the robot is blocked
    # it can still turn on the spot and drive away
    for _ in range(int(math.pi / 1.0 / 0.05)):
        w.step([0.0, 1.0])
    x_before = w.pose[0]
    for _ in range(10):
        w.step([0.5, 0.0])
    assert not w.bumped and w.pose[0] < x_before - 0.2


def test_laser_ranges_equal_analytic_distances_in_a_room():
    robot = KompaiLike(range_noise=0.0, rays_per_beam=1, n_beams=4, fov=math.radians(270))
    w = FakeWorld(room(6.0, 4.0), robot=robot, seed=0)
    e = w.reset(start=(2.0, 1.0, 0.0))
    # beams at -101.25, -33.75, 33.75, 101.25 degrees; walls x=0, x=6, y=0, y=4
    expected = []
    for a in np.radians([-101.25, -33.75, 33.75, 101.25]):
        c, s = math.cos(a), math.sin(a)
        t = min(t for t in [(6 - 2) / c if c > 0 else math.inf, (0 - 2) / c if c < 0 else math.inf,
                            (4 - 1) / s if s > 0 else math.inf, (0 - 1) / s if s < 0 else math.inf])
        expected.append(min(t, 8.0))
    np.testing.assert_allclose(e[2:], expected, rtol=1e-12)


def test_laser_sees_a_rotated_box_and_reads_max_range_into_the_open():
    robot = KompaiLike(range_noise=0.0, rays_per_beam=1, n_beams=3, fov=math.radians(270))
    desc = room(20.0, 20.0).with_boxes([Box("crate", (5.0, 10.0), (1.0, 1.0, 1.0),
                                            yaw=math.pi / 4, kind="furniture")])
    w = FakeWorld(desc, robot=robot, seed=0)
    e = w.reset(start=(2.0, 10.0, 0.0))  # the middle beam points at the crate's corner
    assert e[3] == pytest.approx(5.0 - math.sqrt(0.5) - 2.0, abs=1e-12)
    assert e[2] == pytest.approx(8.0)  # 10 m to the south wall: beyond the 8 m range


def test_sensor_noise_is_seeded():
    a = FakeWorld(room(), seed=3)
    b = FakeWorld(room(), seed=3)
    c = FakeWorld(room(), seed=4)
    ea = [a.step([0.2, 0.1]) for _ in range(5)]
    eb = [b.step([0.2, 0.1]) for _ in range(5)]
    ec = [c.step([0.2, 0.1]) for _ in range(5)]
    np.testing.assert_array_equal(ea, eb)
    assert not np.array_equal(ea, ec)
    # reset with a seed restarts the same noise
    a.reset(seed=9, start="middle")
    b.reset(seed=9, start="middle")
    np.testing.assert_array_equal(a.step([0.1, 0.0]), b.step([0.1, 0.0]))


def test_commands_are_checked_and_clipped():
    w = FakeWorld(room(), seed=0)
    with pytest.raises(ValueError, match="shape"):
        w.step([0.1, 0.2, 0.3])
    with pytest.raises(ValueError, match="finite"):
        w.step([np.nan, 0.0])
    e = w.step([5.0, 0.0])
    assert e[0] == pytest.approx(w.robot.max_speed)


def test_start_inside_a_wall_is_refused():
    w = FakeWorld(room(6.0, 4.0), seed=0)
    with pytest.raises(ValueError, match="wall_east"):
        w.reset(start=(5.9, 2.0, 0.0))


def test_placed_object_blocks_and_is_seen_then_removed():
    robot = KompaiLike(range_noise=0.0, rays_per_beam=1)
    w = FakeWorld(room(6.0, 4.0), robot=robot, seed=0)
    w.reset(start=(1.0, 2.0, 0.0))
    w.place_object(Box("parcel", (2.5, 2.0), (0.4, 0.4, 0.5), kind="object"))
    front = w.observe()[9:11]  # the two beams either side of the heading
    assert np.all(front < 1.4)
    for _ in range(60):
        w.step([0.5, 0.0])
    assert w.bumped and w.pose[0] == pytest.approx(2.3 - 0.3, abs=0.026)
    w.remove_object("parcel")
    assert np.all(w.observe()[9:11] > 3.5)
    with pytest.raises(KeyError, match="parcel"):
        w.remove_object("parcel")


def test_khepera_ir_levels_rise_as_it_nears_a_wall():
    robot = KheperaLike(range_noise=0.0)
    w = FakeWorld(room(0.6, 0.4), robot=robot, seed=0)
    e = w.reset(start=(0.3, 0.2, 0.0))
    assert e.shape == (10,) and np.all(e[2:] == 0)
    levels = []
    for _ in range(40):
        e = w.step(robot.command("forward"))
        levels.append(e[4])  # ir_2: front, 12 degrees left
    assert levels[-1] == 2 and 1 in levels  # far, then medium, then close
    assert w.bumped
    run = robot.symbols(np.array([e, e]))
    assert run == [(0, 2, 2, 2, 2, 0, 0, 0), "forward", (0, 2, 2, 2, 2, 0, 0, 0)]


def test_object_overlapping_the_robot_is_refused_and_nothing_changes():
    w = FakeWorld(room(6.0, 4.0), robot=KompaiLike(range_noise=0.0), seed=0)
    w.reset(start=(2.0, 2.0, 0.0))
    with pytest.raises(ValueError, match=r"object 'crate'.*overlaps the kompai robot"):
        w.place_object(Box("crate", (2.2, 2.0), (0.4, 0.4, 0.5), kind="object"))
    assert w.objects == ()
    w.place_object(Box("crate", (2.6, 2.0), (0.4, 0.4, 0.5), kind="object"))  # just clear
    for _ in range(40):
        w.step([-0.5, 0.0])
    assert w.pose[0] == pytest.approx(1.0, abs=0.03)
