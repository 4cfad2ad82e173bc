"""The DART world: built from a description, stops at walls, rays match the analytic ones."""

import math

import numpy as np
import pytest

pytest.importorskip("dartpy")

from hpsl.robots import Environment, KheperaLike, KompaiLike  # noqa: E402
from hpsl.worlds import Box, FakeWorld, room  # noqa: E402
from hpsl.worlds.dart import DartWorld, build_world  # noqa: E402
from hpsl.worlds.geometry import BoxSet, ray_distances  # noqa: E402


def test_build_world_has_one_static_skeleton_per_box():
    desc = room()
    world = build_world(desc)
    assert world.getNumSkeletons() == len(desc.boxes)
    assert world.getTimeStep() == 0.01
    for box in desc.boxes:
        skel = world.getSkeleton("box:" + box.name)
        assert skel is not None and not skel.isMobile()


def test_dart_world_is_an_environment():
    w = DartWorld(room(), seed=0)
    assert isinstance(w, Environment)
    assert w.substeps == 5 and w.layout.dim == 22


def test_control_period_must_be_a_multiple_of_the_physics_step():
    with pytest.raises(ValueError, match="whole multiple"):
        DartWorld(room(), time_step=0.03)


def test_kompai_stops_at_a_wall_in_dart():
    w = DartWorld(room(6.0, 4.0), robot=KompaiLike(range_noise=0.0), seed=0)
    w.reset(start=(4.5, 2.0, 0.0))
    bumped = False
    for _ in range(60):  # 3 s at 0.5 m/s: 1.5 m asked for, 1.2 m free
        w.step([0.5, 0.0])
        bumped |= w.bumped
        assert w.pose[0] < 6.0 - 0.3 + 0.01
    assert bumped
    assert w.pose[0] == pytest.approx(6.0 - 0.3, abs=0.01)
    assert abs(w.pose[1] - 2.0) < 0.01  # head-on: no sliding


def test_khepera_stops_at_a_wall_in_dart():
    robot = KheperaLike(range_noise=0.0)
    w = DartWorld(room(0.6, 0.4), robot=robot, seed=0)
    w.reset(start=(0.4, 0.2, 0.0))
    for _ in range(40):
        e = w.step(robot.command("forward"))
    assert w.bumped
    assert w.pose[0] == pytest.approx(0.6 - robot.radius, abs=0.003)
    assert e[4] == 2 and e[5] == 2  # the two front sensors read "close"


@pytest.mark.parametrize("pose", [(1.0, 1.0, 0.0), (3.0, 2.5, 2.0), (5.2, 0.7, -2.6)])
def test_dart_rays_equal_analytic_ray_box_intersections(pose):
    desc = room(6.0, 4.0).with_boxes([Box("table", (3.0, 1.2), (1.2, 0.6, 0.75), yaw=0.4,
                                          kind="furniture")])
    robot = KompaiLike(range_noise=0.0)
    w = DartWorld(desc, robot=robot, seed=0)
    w.reset(start=pose)
    got = w.ray_distances()
    expected = ray_distances(BoxSet.of(desc.boxes), np.array(pose[:2]),
                             pose[2] + robot.ray_angles, robot.ray_reach, robot.sensor_height)
    assert np.all(np.isfinite(expected))  # every ray hits something inside a 6 x 4 room
    np.testing.assert_allclose(got, expected, atol=1e-6)


def test_dart_laser_equals_analytic_rays_at_random_apartment_poses():
    # Bullet's raycast used to report hits beyond a box's edge (metres off near corners,
    # e.g. past the kitchen counter's end at the first pose); DART's detector is exact.
    from hpsl.worlds import apartment
    from hpsl.worlds.planning import GridPlanner
    desc = apartment()
    robot = KompaiLike(range_noise=0.0)
    w = DartWorld(desc, robot=robot, seed=0)
    boxes = BoxSet.of(desc.boxes)
    planner = GridPlanner(desc, robot.radius, robot.height)
    rng = np.random.default_rng(1)
    x0, y0, x1, y1 = desc.bounds
    poses = [(11.4043, 1.81, -2.1196)]
    while len(poses) < 300:
        p = (rng.uniform(x0, x1), rng.uniform(y0, y1), rng.uniform(-math.pi, math.pi))
        if planner.is_free(p):
            poses.append(p)
    for pose in poses:
        w.reset(start=pose)
        expected = ray_distances(boxes, np.array(pose[:2]), pose[2] + robot.ray_angles,
                                 robot.ray_reach, robot.sensor_height)
        np.testing.assert_allclose(w.ray_distances(), expected, atol=1e-6,
                                   err_msg=f"pose {pose}")


def test_fake_and_dart_agree_on_the_same_description():
    desc = room(6.0, 4.0).with_boxes([Box("table", (4.8, 1.0), (1.0, 0.8, 0.75),
                                          kind="furniture")])
    robot = KompaiLike(range_noise=0.0)
    fake = FakeWorld(desc, robot=robot, seed=0)
    dart = DartWorld(desc, robot=robot, seed=0)
    start = (1.0, 1.0, 0.5)
    np.testing.assert_allclose(fake.reset(start=start), dart.reset(start=start), atol=1e-6)
    commands = [(0.4, 0.0)] * 20 + [(0.3, -0.6)] * 20 + [(0.5, 0.2)] * 20
    for u in commands:
        ef, ed = fake.step(u), dart.step(u)
    # same path within a few centimetres after 3 s of driving, same scan but for beam-edge effects
    assert np.linalg.norm(fake.pose[:2] - dart.pose[:2]) < 0.05
    assert abs(fake.pose[2] - dart.pose[2]) < 0.02
    diff = np.abs(ef[2:] - ed[2:])
    # a ray grazing an edge may hit in one world and miss in the other: allow one beam
    assert np.median(diff) < 0.02 and np.sum(diff > 0.1) <= 1


def test_placed_object_is_seen_and_blocks_in_dart_then_removed():
    robot = KompaiLike(range_noise=0.0, rays_per_beam=1)
    w = DartWorld(room(6.0, 4.0), robot=robot, seed=0)
    w.reset(start=(1.0, 2.0, 0.0))
    w.place_object(Box("parcel", (2.5, 2.0), (0.4, 0.4, 0.5), kind="object"))
    assert np.all(w.observe()[9:11] < 1.4)
    for _ in range(50):
        w.step([0.5, 0.0])
    assert w.bumped and w.pose[0] == pytest.approx(2.0, abs=0.01)
    w.remove_object("parcel")
    assert np.all(w.observe()[9:11] > 3.5)
    for _ in range(5):
        w.step([0.5, 0.0])
    assert not w.bumped and w.pose[0] > 2.05


def test_object_overlapping_the_robot_is_refused_in_dart():
    w = DartWorld(room(6.0, 4.0), robot=KompaiLike(range_noise=0.0), seed=0)
    w.reset(start=(2.0, 2.0, 0.0))
    with pytest.raises(ValueError, match="object 'crate'.*overlaps"):
        w.place_object(Box("crate", (2.2, 2.0), (0.4, 0.4, 0.5), kind="object"))
    assert w.objects == () and w.world.getNumSkeletons() == 4 + 1  # walls and the robot


def test_dart_robot_carries_out_each_command_within_one_physics_step():
    # The servo force limit used to allow only 0.3 m/s of change per 0.01 s step, so
    # alternating full reverse / full ahead drifted backwards (x = 4.48 after 10 s).
    from hpsl.robots import dart as robot_dart
    robot = KompaiLike(range_noise=0.0)
    w = DartWorld(room(10.0, 10.0), robot=robot, seed=0)
    w.reset(start=(5.0, 5.0, 0.0))
    robot_dart.command_unicycle(w.skeleton, robot.max_speed, 0.0)
    w.world.step()
    assert w.skeleton.getVelocity(0) == pytest.approx(robot.max_speed, abs=1e-6)
    fake = FakeWorld(room(10.0, 10.0), robot=robot, seed=0)
    for command in ([robot.max_speed, 0.0], [0.0, robot.max_turn]):
        w.reset(start=(5.0, 5.0, 0.0))
        fake.reset(start=(5.0, 5.0, 0.0))
        for i in range(100):
            u = command if i % 2 else [-c for c in command]
            w.step(u)
            fake.step(u)
        np.testing.assert_allclose(w.pose, fake.pose, atol=1e-3)


def test_reset_puts_the_robot_at_rest():
    w = DartWorld(room(), seed=0)
    w.reset(start=(2.0, 2.0, 0.0))
    for _ in range(10):
        w.step([0.5, 0.5])
    w.reset(start=(2.0, 2.0, 0.0))
    np.testing.assert_allclose(w.skeleton.getVelocities(), 0.0)
    w.step([0.0, 0.0])
    np.testing.assert_allclose(w.pose, [2.0, 2.0, 0.0], atol=1e-9)
    assert math.isclose(w.time, 0.05)


URDF = """<?xml version="1.0"?>
<robot name="walls">
  <link name="base">
    <collision><origin xyz="2 0 1" rpy="0 0 0"/><geometry><box size="4 0.1 2"/></geometry></collision>
    <collision><origin xyz="0 2 0.5" rpy="0 0 1.5707963267948966"/>
      <geometry><box size="4 0.1 1"/></geometry></collision>
    <collision><origin xyz="2 2 -0.05"/><geometry><box size="10 10 0.1"/></geometry></collision>
  </link>
</robot>
"""

SDF = """<?xml version="1.0"?>
<sdf version="1.6"><world name="w">
  <model name="crate"><static>true</static><pose>3 1 0.25 0 0 0.5</pose>
    <link name="body">
      <inertial><mass>1</mass></inertial>
      <collision name="c"><geometry><box><size>0.5 0.4 0.5</size></box></geometry></collision>
      <visual name="v"><geometry><box><size>0.5 0.4 0.5</size></box></geometry></visual>
    </link></model>
  <model name="ball"><static>true</static><pose>1 1 0.2 0 0 0</pose>
    <link name="body"><inertial><mass>1</mass></inertial>
      <collision name="c"><geometry><sphere><radius>0.2</radius></sphere></geometry></collision>
    </link></model>
</world></sdf>
"""


def test_urdf_boxes_become_a_description_for_both_worlds(tmp_path):
    from hpsl.worlds import StartPose
    from hpsl.worlds.dart import description_from_file

    path = tmp_path / "walls.urdf"
    path.write_text(URDF)
    desc = description_from_file(path, starts=[StartPose("s", (2.0, 1.0, math.pi / 2))])
    assert desc.name == "walls" and len(desc.boxes) == 2  # the ground box is left out
    south, west = desc.boxes
    assert south.center == pytest.approx((2.0, 0.0)) and south.size == (4.0, 0.1, 2.0)
    assert west.yaw == pytest.approx(math.pi / 2) and west.z == pytest.approx(0.0)
    assert desc.bounds == pytest.approx((-0.05, -0.05, 4.0, 4.0))
    robot = KompaiLike(range_noise=0.0, rays_per_beam=1)
    fake = FakeWorld(desc, robot=robot, start="s")
    dart = DartWorld(desc, robot=robot, start="s")
    np.testing.assert_allclose(fake.ray_distances(), dart.ray_distances(), atol=1e-6)


def test_sdf_boxes_load_and_other_shapes_are_refused_or_skipped(tmp_path):
    from hpsl.worlds import WorldDescriptionError
    from hpsl.worlds.dart import description_from_file

    path = tmp_path / "crate.sdf"
    path.write_text(SDF)
    with pytest.raises(WorldDescriptionError, match="ball/body/0 is a SphereShape"):
        description_from_file(path)
    desc = description_from_file(path, ignore_other_shapes=True)
    (crate,) = desc.boxes
    assert crate.center == pytest.approx((3.0, 1.0)) and crate.yaw == pytest.approx(0.5)
    assert crate.size == pytest.approx((0.5, 0.4, 0.5)) and crate.z == pytest.approx(0.0)
    bad = tmp_path / "x.obj"
    bad.write_text("")
    with pytest.raises(WorldDescriptionError, match="cannot read '.obj' files"):
        description_from_file(bad)
