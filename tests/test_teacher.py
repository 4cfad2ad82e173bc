"""The scripted teacher: reaches its goals, labels its steps, is seeded, drives DART too."""

import math

import numpy as np
import pytest

from hpsl.robots import KheperaLike
from hpsl.teacher import (Behavior, GoTo, Imperfection, Teacher, TeacherFailed,
                          apartment_behaviors, corridor_tasks, record)
from hpsl.worlds import Box, FakeWorld, apartment, corridor


@pytest.fixture(scope="module")
def flat():
    return FakeWorld(apartment(), seed=0)


def _regions_visited(desc, poses):
    seq = []
    for x, y, _ in poses:
        r = desc.region_at(x, y)
        if r is not None and (not seq or seq[-1] != r):
            seq.append(r)
    return seq


def test_to_tv_demonstration_reaches_the_tv(flat):
    teacher = Teacher(flat, seed=1)
    demo = teacher.demonstrate(apartment_behaviors()["ToTV"], start="2")
    assert demo.label == "ToTV" and demo.rate == 20.0 and demo.layout == flat.layout
    assert demo.step_labels == ("ToTV",) * len(demo)
    assert flat.description.region("1").contains(*flat.pose[:2])
    np.testing.assert_array_equal(demo.events[0, :2], [0.0, 0.0])
    # it ends standing still for a second at the TV: stopping at the goal is demonstrated
    np.testing.assert_array_equal(demo.events[-20:, :2], 0.0)
    assert np.ptp(teacher.last_poses[-20:], axis=0).max() < 1e-9
    assert teacher.last_poses.shape == (len(demo), 3)
    assert 5.0 < demo.duration < 60.0


def test_to_kitchen_goes_left_through_the_corridor_then_right_to_the_kitchen(flat):
    teacher = Teacher(flat, seed=2)
    teacher.demonstrate(apartment_behaviors()["ToKitchen"], start="7")
    visited = _regions_visited(flat.description, teacher.last_poses)
    assert visited[0] == "7" and visited[-1] == "2"
    assert visited.index("6") < visited.index("5")
    assert abs(flat.pose[2] - math.pi / 2) < 0.15  # turned around


def test_serve_circles_the_table_clockwise_through_8(flat):
    teacher = Teacher(flat, seed=3)
    teacher.demonstrate(apartment_behaviors()["Serve"], start="2")
    poses = teacher.last_poses
    assert "8" in _regions_visited(flat.description, poses)
    # clockwise seen from above: the angle around the table's centre decreases
    angle = np.unwrap(np.arctan2(poses[:, 1] - 4.0, poses[:, 0] - 9.0))
    assert angle[-1] - angle[0] < -1.8 * math.pi
    assert flat.description.region("2").contains(*flat.pose[:2])


def test_same_seed_same_demonstration_and_starts_vary(flat):
    b = apartment_behaviors()["Wake"]
    a1 = Teacher(flat, seed=5).demonstrations(b, n=2)
    a2 = Teacher(flat, seed=5).demonstrations(b, n=2)
    assert a1 == a2
    assert not np.array_equal(a1[0].events[:5], a1[1].events[:5])  # varied starts
    c = Teacher(flat, seed=6).demonstrations(b, n=1)
    assert c[0] != a1[0]


def test_imperfect_speeds_are_quantized_and_hesitations_stop_the_robot(flat):
    imp = Imperfection(levels=10, hesitation_rate=0.5, speed_noise=0.2)
    demo = Teacher(flat, imperfection=imp, seed=7).demonstrate(
        apartment_behaviors()["ToTV"], start="5")
    v, w = demo.actions[:, 0], demo.actions[:, 1]
    np.testing.assert_allclose(v / 0.08, np.round(v / 0.08), atol=1e-9)
    np.testing.assert_allclose(w / 0.12, np.round(w / 0.12), atol=1e-9)
    moving = np.flatnonzero(np.abs(v) > 0)
    inner = (np.abs(v[moving[0]:moving[-1]]) == 0) & (w[moving[0]:moving[-1]] == 0)
    assert inner.sum() >= 6  # at least one hesitation of >= 0.3 s on the way


def test_a_perfect_teacher_drives_straight_to_a_point():
    env = FakeWorld(apartment(), seed=0)
    b = Behavior("line", [GoTo((10.0, 2.35), "line", tolerance=0.05)], starts=("4",))
    start = np.array([10.95, 2.35, math.pi])
    Teacher(env, imperfection=Imperfection.none(), seed=0).demonstrate(b, start=start)
    assert np.linalg.norm(env.pose[:2] - [10.0, 2.35]) < 0.05


def test_unreachable_goal_fails_clearly():
    env = FakeWorld(apartment(), seed=0)
    b = Behavior("into_the_wall", [GoTo((5.0, 6.0), "x")], starts=("4",))  # a closed pocket
    with pytest.raises(TeacherFailed, match="no route"):
        Teacher(env, seed=0).demonstrate(b)


def test_teacher_needs_a_world_environment():
    with pytest.raises(TypeError, match="needs an environment with 'robot'"):
        Teacher(object())


def test_load_transport_unload_labels_the_three_skills_in_order():
    env = FakeWorld(corridor(), robot=KheperaLike(), seed=0)
    teacher = Teacher(env, seed=4)
    demo = teacher.demonstrate(corridor_tasks()["LoadTransportUnload"])
    labels = demo.step_labels
    order = [labels[0]] + [b for a, b in zip(labels, labels[1:]) if a != b]
    assert order == ["load", "corridor", "unload"]
    (parcel,) = env.objects  # loaded at the top, unloaded and pushed onto the pile
    assert env.description.region("pile").contains(*parcel.center)
    assert abs(abs(env.pose[2]) - math.pi) < 0.15  # turned to go for another object
    symbols = env.robot.symbols(demo.events)  # the discrete setting
    assert len(symbols) == 2 * len(demo) - 1


def test_record_makes_n_demonstrations_per_behavior():
    env = FakeWorld(corridor(), robot=KheperaLike(), seed=0)
    tasks = corridor_tasks()
    demos = record(env, [tasks["Load"], tasks["Unload"]], n=2, seed=0)
    assert [d.label for d in demos] == ["Load", "Load", "Unload", "Unload"]
    assert all(isinstance(o, Box) for o in env.objects)


def test_teacher_drives_the_dart_world_to_the_goal():
    pytest.importorskip("dartpy")
    from hpsl.worlds.dart import DartWorld

    env = DartWorld(apartment(), seed=0)
    demo = Teacher(env, seed=1).demonstrate(apartment_behaviors()["Wake"], start="3")
    assert env.description.region("5").contains(*env.pose[:2])
    assert demo.layout == env.layout and len(demo) > 100


def test_unload_pushes_the_parcel_onto_the_pile_for_several_seeds():
    # Seeds 33 and 54 used to swing the parcel off the pile: "drive straight" had the
    # full turn-rate error of free driving during the 10 cm push.
    env = FakeWorld(corridor(), robot=KheperaLike(), seed=0)
    unload = corridor_tasks()["Unload"]
    for seed in (0, 1, 2, 3, 33, 54):
        Teacher(env, seed=seed).demonstrate(unload)
        (parcel,) = env.objects
        assert env.description.region("pile").contains(*parcel.center), (seed, parcel.center)


def test_behavior_objects_may_stand_where_the_robot_was_left():
    # place_object refuses an object on the robot: the teacher moves the robot to the
    # start before it puts the behavior's objects down.
    env = FakeWorld(corridor(), robot=KheperaLike(), seed=0)
    env.reset(start=(0.07, 1.11, 0.0))  # where Load's parcel waits
    demo = Teacher(env, seed=0).demonstrate(corridor_tasks()["Load"])
    assert demo.step_labels[0] == "load" and env.objects == ()


@pytest.mark.parametrize("name, start, goal, heading", [
    ("ToKitchen", "7", "2", math.pi / 2), ("Serve", "2", "2", -math.pi / 2)])
def test_to_kitchen_and_serve_reach_their_goal_in_dart(name, start, goal, heading):
    pytest.importorskip("dartpy")
    from hpsl.worlds.dart import DartWorld

    env = DartWorld(apartment(), seed=0)
    teacher = Teacher(env, seed=2)
    teacher.demonstrate(apartment_behaviors()[name], start=start)
    assert env.description.region(goal).contains(*env.pose[:2])
    assert abs(math.remainder(env.pose[2] - heading, 2 * math.pi)) < 0.15
    visited = _regions_visited(env.description, teacher.last_poses)
    assert ("8" in visited) if name == "Serve" else (visited.index("6") < visited.index("5"))


def test_to_tv_reaches_the_tv_from_every_start(flat):
    behavior = apartment_behaviors()["ToTV"]
    teacher = Teacher(flat, seed=8)
    for start in behavior.starts:
        teacher.demonstrate(behavior, start=start)
        assert flat.description.region("1").contains(*flat.pose[:2]), start


def test_a_demonstration_records_where_and_when_and_its_seed(flat):
    behavior = apartment_behaviors()["ToTV"]
    teacher = Teacher(flat, seed=1)
    demo = teacher.demonstrate(behavior, start="4")
    # the true pose at every event, the time of every event, the world, the start asked and the one used
    assert np.array_equal(demo.poses, teacher.last_poses)
    np.testing.assert_allclose(demo.timestamps, np.arange(len(demo)) * 0.05, atol=1e-9)
    assert (demo.world, demo.start) == ("apartment", "4")
    assert flat.description.region("4").contains(*demo.start_pose[:2])
    assert np.array_equal(demo.poses[0], demo.start_pose)
    # from the teacher's seed stream: SeedSequence(1, spawn_key=(0,)); the next one is (1,)
    assert (demo.seed, demo.spawn_key) == (1, (0,))
    assert teacher.demonstrate(behavior, start="4").spawn_key == (1,)
    # given a seed: that seed, and it records the same demonstration again, on a fresh teacher too
    again = teacher.demonstrate(behavior, start="5", seed=77)
    assert (again.seed, again.spawn_key, again.start) == (77, (), "5")
    assert Teacher(flat, seed=9).demonstrate(behavior, start=again.start, seed=again.seed) == again
    # a pose as start: no start name, the pose itself
    x, y = flat.description.region("4").center
    posed = teacher.demonstrate(behavior, start=(x, y, 0.5), seed=3)
    assert posed.start is None and posed.start_pose == (x, y, 0.5)
    # a teacher without a seed cannot say how to draw it again
    assert Teacher(flat).demonstrate(behavior, start="4").seed is None


#: Cross-machine tolerance of the teacher's fake-world trajectories. Measured: forcing
#: numpy's baseline SIMD path and a generic OpenBLAS kernel (NPY_DISABLE_CPU_FEATURES=
#: "X86_V3 X86_V4 AVX512_ICL AVX512_SPR", OPENBLAS_CORETYPE=Prescott) moves 25 of 13,420
#: values by at most 2.7e-15; 1e-9 leaves five orders of magnitude for other CPUs and
#: libms while any change to what the teacher does moves values by far more.
TRAJECTORY_ATOL = 1e-9


def _two_demonstrations():
    teacher = Teacher(FakeWorld(apartment(), seed=0), seed=0)
    behaviors = apartment_behaviors()
    return (teacher.demonstrate(behaviors["ToTV"], start="4", seed=11), teacher.demonstrate(behaviors["Wake"]))


def test_recording_poses_and_seeds_left_the_trajectories_as_they_were():
    """The events of two fake-world demonstrations are those recorded at ce080ba, before the
    teacher recorded poses, timestamps, world, start and seed (the new fields are records
    only): the same length, and every value within TRAJECTORY_ATOL on any machine."""
    from pathlib import Path

    golden = np.load(Path(__file__).parent / "data" / "teacher-trajectories.npz")
    for demo, key in zip(_two_demonstrations(), ("totv", "wake")):
        assert demo.events.shape == golden[key].shape, "the teacher's trajectories changed length"
        np.testing.assert_allclose(demo.events, golden[key], rtol=0, atol=TRAJECTORY_ATOL,
                                   err_msg="the teacher's trajectories changed")


def test_the_same_seed_gives_byte_identical_trajectories_in_one_process():
    """On one machine and one set of versions, the same seeds give the same bytes."""
    first, again = _two_demonstrations(), _two_demonstrations()
    for a, b in zip(first, again):
        assert a.events.tobytes() == b.events.tobytes()
