"""The grid route planner: collision-free, around obstacles, clear when blocked."""

import numpy as np
import pytest

from hpsl.worlds import Box, WorldDescription, apartment, room
from hpsl.worlds.geometry import BoxSet, disc_overlaps
from hpsl.worlds.planning import GridPlanner, NoRoute


def _room_with(box):
    r = room(6.0, 4.0)
    return WorldDescription(name="room", bounds=r.bounds, boxes=r.boxes + (box,))


def test_route_goes_around_a_box_and_keeps_clear_of_it():
    desc = _room_with(Box("block", (3.0, 2.0), (1.0, 2.2, 1.0)))
    planner = GridPlanner(desc, radius=0.3)
    route = planner.route((1.0, 2.0, 0.0), (5.0, 2.0))
    np.testing.assert_allclose(route[-1], [5.0, 2.0])
    boxes = BoxSet.of(desc.boxes)
    assert not any(disc_overlaps(boxes, p, 0.3, 0.0, 1.0) for p in route)
    assert np.abs(route[:, 1] - 2.0).max() > 1.1 + 0.3  # it had to leave the straight line
    steps = np.linalg.norm(np.diff(route, axis=0), axis=1)
    assert steps.max() < 0.15  # consecutive cells


def test_blocked_goal_raises_no_route():
    desc = _room_with(Box("divider", (3.0, 2.0), (0.2, 4.0, 1.0)))
    planner = GridPlanner(desc, radius=0.3)
    with pytest.raises(NoRoute, match="no route"):
        planner.route((1.0, 2.0), (5.0, 2.0))


def test_apartment_areas_are_connected():
    desc = apartment()
    planner = GridPlanner(desc, radius=0.3)
    boxes = BoxSet.of(desc.boxes)
    for a, b in [("7", "2"), ("3", "5"), ("4", "1"), ("2", "8")]:
        start, goal = desc.resolve_start(a)[:2], np.array(desc.region(b).center)
        route = planner.route(start, goal)
        path = np.vstack([start, route])
        # The robot's disc, checked with the exact geometry (not the planner's grid),
        # stays clear of every box along the whole route, sampled every 2 cm.
        for p, q in zip(path[:-1], path[1:]):
            for f in np.linspace(0.0, 1.0, max(2, int(np.linalg.norm(q - p) / 0.02) + 1)):
                assert not disc_overlaps(boxes, p + f * (q - p), 0.3, 0.0, 1.0), (a, b, p, q)
        length = np.linalg.norm(np.diff(path, axis=0), axis=1).sum()
        assert np.linalg.norm(goal - start) <= length < 2.5 * np.linalg.norm(goal - start)
        np.testing.assert_array_equal(route[-1], goal)


def test_segment_free_sees_obstacles_between_points():
    planner = GridPlanner(_room_with(Box("block", (3.0, 2.0), (1.0, 2.2, 1.0))), radius=0.3)
    assert planner.segment_free((1.0, 2.0), (1.8, 2.0))
    assert not planner.segment_free((1.0, 2.0), (5.0, 2.0))   # through the block
    assert not planner.segment_free((1.0, 2.0), (1.0, 3.9))   # too close to the north wall
    assert planner.is_free((1.0, 2.0)) and not planner.is_free((3.0, 2.0))
