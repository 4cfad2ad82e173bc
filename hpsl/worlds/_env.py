"""What the fake and the DART environments share: reset, step, events, objects, noise."""

from __future__ import annotations

from typing import Any, Iterable

import numpy as np

from hpsl.robots.base import EventLayout, RangeRobot
from hpsl.worlds.description import Box, WorldDescription
from hpsl.worlds.geometry import BoxSet, disc_overlaps


class SimulatedRobot:
    """One robot in one world, stepped at the robot's control period.

    Subclasses provide the physics: :meth:`_place` (teleport to a pose, at rest),
    :meth:`_advance` (drive at ``(v, omega)`` for one control period, return whether a
    collision stopped it), :meth:`_read_pose`, :meth:`_cast` (raw ray distances from
    the robot's centre) and :meth:`_objects_changed`.
    """

    def __init__(self, description: WorldDescription, robot: RangeRobot,
                 seed: int | None = None) -> None:
        if not isinstance(description, WorldDescription):
            raise TypeError(f"description must be a WorldDescription, got "
                            f"{type(description).__name__}")
        if not isinstance(robot, RangeRobot):
            raise TypeError(f"robot must be a RangeRobot (KompaiLike, KheperaLike), got "
                            f"{type(robot).__name__}")
        self.description = description
        self.robot = robot
        self.layout: EventLayout = robot.layout
        self.dt: float = robot.dt
        self.laser_angles: np.ndarray | None = robot.laser_angles
        self.time = 0.0
        self.bumped = False
        self._rng = np.random.default_rng(seed)
        self._objects: dict[str, Box] = {}
        self._ray_angles = robot.ray_angles

    # -- the Environment interface --------------------------------------------------------
    @property
    def pose(self) -> np.ndarray:
        """``(x, y, theta)`` in the world frame, theta wrapped to (-pi, pi]."""
        p = np.array(self._read_pose(), dtype=float)
        p[2] = np.arctan2(np.sin(p[2]), np.cos(p[2]))
        return p

    def reset(self, seed: int | None = None, start: Any = None) -> np.ndarray:
        """Put the robot at rest at ``start`` (a start or region name, a pose, or ``None``
        for the world's first start) and return ``(0, y_0)``. A ``seed`` restarts the
        sensor noise; without one the noise stream continues. Placed objects stay."""
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        pose = self.description.resolve_start(start)
        hit = self._under_robot(pose, self.description.boxes + self.objects)
        if hit:
            raise ValueError(f"start pose {pose.tolist()} puts the {self.robot.name} robot "
                             f"(radius {self.robot.radius} m) inside {hit}")
        self._place(pose)
        self.time = 0.0
        self.bumped = False
        return self.robot.event(np.zeros(self.layout.n_action), self.observe())

    def step(self, command: Any) -> np.ndarray:
        """Drive with ``command`` for one control period; return ``(command, y_next)``.

        The command is clipped to the robot's limits and the clipped one is recorded.
        """
        u = self.robot.limit(command)
        v, omega = self.robot.to_unicycle(u)
        self.bumped = bool(self._advance(v, omega))
        self.time += self.dt
        return self.robot.event(u, self.observe())

    # -- sensing --------------------------------------------------------------------------
    def ray_distances(self) -> np.ndarray:
        """Raw distances of every sensor ray from the robot's centre (``inf``: no hit)."""
        return self._cast(self.pose)

    def observe(self) -> np.ndarray:
        """A fresh (noisy) observation ``y`` at the current pose."""
        return self.robot.observe(self.ray_distances(), self._rng)

    # -- objects the teacher places and removes ------------------------------------------
    @property
    def objects(self) -> tuple[Box, ...]:
        """Boxes placed with :meth:`place_object`, in placement order."""
        return tuple(self._objects.values())

    def place_object(self, box: Box) -> None:
        """Put a solid box into the world (or move the one of the same name)."""
        if not isinstance(box, Box):
            raise TypeError(f"place_object takes a Box, got {type(box).__name__}")
        if any(b.name == box.name for b in self.description.boxes):
            raise ValueError(f"{box.name!r} names a fixed box of world "
                             f"{self.description.name!r}; objects need their own names")
        # An object dropped onto the robot would pin it in the fake world while DART
        # pushes it out: refuse it, so both worlds stay alike.
        if self._under_robot(self.pose, [box]):
            raise ValueError(f"object {box.name!r} at {list(box.center)} (size "
                             f"{list(box.size)}) overlaps the {self.robot.name} robot at "
                             f"{self.pose.round(3).tolist()} (radius {self.robot.radius} m)")
        self._objects[box.name] = box
        self._objects_changed()

    def remove_object(self, name: str) -> None:
        """Take a placed object out of the world."""
        if name not in self._objects:
            raise KeyError(f"no placed object {name!r}; placed: {list(self._objects)}")
        del self._objects[name]
        self._objects_changed()

    def _under_robot(self, pose: np.ndarray, boxes: Iterable[Box]) -> list[str]:
        """Names of the ``boxes`` the robot's disc at ``pose`` overlaps."""
        boxes = tuple(boxes)
        args = (pose[:2], self.robot.radius, 0.0, self.robot.height)
        if not boxes or not disc_overlaps(BoxSet.of(boxes), *args):
            return []
        return [b.name for b in boxes if disc_overlaps(BoxSet.of([b]), *args)]

    def world_angles(self, pose: np.ndarray) -> np.ndarray:
        return pose[2] + self._ray_angles

    # -- provided by the physics ---------------------------------------------------------
    def _place(self, pose: np.ndarray) -> None:
        raise NotImplementedError

    def _advance(self, v: float, omega: float) -> bool:
        raise NotImplementedError

    def _read_pose(self) -> np.ndarray:
        raise NotImplementedError

    def _cast(self, pose: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _objects_changed(self) -> None:
        raise NotImplementedError
