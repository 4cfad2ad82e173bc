"""A pure-numpy environment: boxes, analytic rays, a kinematic drive that stops at walls.

:class:`FakeWorld` implements :class:`hpsl.robots.Environment` on the same
:class:`~hpsl.worlds.description.WorldDescription` as the DART world, without DART: for
fast tests of everything above the robot, and as a quick simulator in its own right.
"""

from __future__ import annotations

import numpy as np

from hpsl.robots.base import RangeRobot
from hpsl.robots.kompai import KompaiLike
from hpsl.worlds._env import SimulatedRobot
from hpsl.worlds.description import WorldDescription
from hpsl.worlds.geometry import BoxSet, disc_overlaps, ray_distances


class FakeWorld(SimulatedRobot):
    """A robot in a world of boxes, integrated kinematically.

    Each control period is split into ``substeps`` unicycle integration steps. A
    substep whose new position would make the robot's disc overlap a box is not
    taken, and the robot stops moving forward or back for the rest of the period
    (turning on the spot stays possible): it never passes through a wall, and
    :attr:`bumped` says it hit one. Sensor rays are exact ray–box intersections;
    the robot description adds the seeded noise.

    Parameters
    ----------
    description
        The world.
    robot
        The robot description (default :class:`~hpsl.robots.KompaiLike`).
    seed
        Seeds the sensor noise.
    substeps
        Integration steps per control period (5 matches the DART world's 0.01 s steps
        at 20 Hz).
    start
        Where :meth:`reset` is first called (see
        :meth:`WorldDescription.resolve_start`).
    """

    def __init__(self, description: WorldDescription, robot: RangeRobot | None = None,
                 seed: int | None = None, substeps: int = 5, start=None) -> None:
        super().__init__(description, robot if robot is not None else KompaiLike(), seed)
        if isinstance(substeps, bool) or not isinstance(substeps, int) or substeps < 1:
            raise ValueError(f"substeps must be a positive int, got {substeps!r}")
        self.substeps = substeps
        self._state = np.zeros(3)
        self._objects_changed()
        self.reset(start=start)

    def _objects_changed(self) -> None:
        self._boxes = BoxSet.of(self.description.boxes + self.objects)

    def _place(self, pose: np.ndarray) -> None:
        self._state = np.array(pose, dtype=float)

    def _read_pose(self) -> np.ndarray:
        return self._state

    def _cast(self, pose: np.ndarray) -> np.ndarray:
        return ray_distances(self._boxes, pose[:2], self.world_angles(pose),
                             self.robot.ray_reach, self.robot.sensor_height)

    def _advance(self, v: float, omega: float) -> bool:
        h = self.dt / self.substeps
        x, y, th = self._state
        r, top = self.robot.radius, self.robot.height
        bumped = False
        for _ in range(self.substeps):
            if v != 0.0 and not bumped:
                mid = th + omega * h / 2  # midpoint heading: exact for arcs to second order
                nx, ny = x + v * h * np.cos(mid), y + v * h * np.sin(mid)
                if disc_overlaps(self._boxes, (nx, ny), r, 0.0, top):
                    bumped = True
                else:
                    x, y = nx, ny
            th += omega * h
        self._state = np.array([x, y, th])
        return bumped
