"""Route planning on a networkx grid graph of a world's free space.

The free space is the floor inside the world's bounds where a disc of the robot's
radius plus a clearance touches no box. Cells are nodes of an 8-connected grid graph;
an edge costs its length, more near obstacles, so routes keep to the middle of
corridors as a person driving would.
"""

from __future__ import annotations

import math
from typing import Sequence

import networkx as nx
import numpy as np

from hpsl.worlds.description import Box, WorldDescription
from hpsl.worlds.geometry import BoxSet


class NoRoute(ValueError):
    """No collision-free route joins the requested points."""


def _clearances(boxes: BoxSet, points: np.ndarray, z0: float, z1: float) -> np.ndarray:
    """Distance from each point (M, 2) to the nearest box footprint overlapping z0..z1."""
    mask = boxes.overlapping(z0, z1)
    if not mask.any():
        return np.full(len(points), np.inf)
    c, s = boxes.cos[mask][:, None], boxes.sin[mask][:, None]
    d = points[None, :, :] - boxes.centers[mask][:, None, :]
    lx = c * d[..., 0] + s * d[..., 1]
    ly = -s * d[..., 0] + c * d[..., 1]
    h = boxes.half[mask]
    ex = np.maximum(np.abs(lx) - h[:, 0:1], 0.0)
    ey = np.maximum(np.abs(ly) - h[:, 1:2], 0.0)
    return np.sqrt(ex ** 2 + ey ** 2).min(axis=0)


class GridPlanner:
    """Shortest collision-free routes for a round robot in a world.

    Parameters
    ----------
    description
        The world.
    radius
        The robot's radius (metres).
    height
        The robot's height: boxes entirely above it are driven under.
    clearance
        Extra margin kept from every box, on top of the radius.
    resolution
        Grid cell size; default a third of the radius.
    extra_boxes
        Objects to avoid besides the world's boxes.
    """

    def __init__(self, description: WorldDescription, radius: float, height: float = 1.0,
                 clearance: float | None = None, resolution: float | None = None,
                 extra_boxes: Sequence[Box] = ()) -> None:
        self.description = description
        self.radius = float(radius)
        self.clearance = float(clearance if clearance is not None else 0.25 * radius)
        self.resolution = float(resolution if resolution is not None else radius / 3)
        if not (self.radius > 0 and self.resolution > 0 and self.clearance >= 0):
            raise ValueError("radius and resolution must be positive and clearance >= 0")
        x0, y0, x1, y1 = description.bounds
        nx_, ny_ = int(math.floor((x1 - x0) / self.resolution)), \
            int(math.floor((y1 - y0) / self.resolution))
        self.origin = np.array([x0, y0]) + self.resolution / 2
        self.shape = (nx_, ny_)
        ii, jj = np.meshgrid(np.arange(nx_), np.arange(ny_), indexing="ij")
        centers = self.origin + self.resolution * np.stack([ii, jj], axis=-1).reshape(-1, 2)
        boxes = BoxSet.of(tuple(description.boxes) + tuple(extra_boxes))
        clear = _clearances(boxes, centers, 0.0, height).reshape(nx_, ny_)
        self.clearance_map = clear
        self.free = clear > self.radius + self.clearance
        self.graph = self._graph(clear)

    def _graph(self, clear: np.ndarray) -> nx.Graph:
        g = nx.Graph()
        nx_, ny_ = self.shape
        # keeping well away from walls: up to 2x the cost at the edge of the free space
        prefer = 2.0 * (self.radius + self.clearance)
        penalty = 1.0 + np.clip((prefer - clear) / prefer, 0.0, 1.0)
        free = self.free
        for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1)):
            length = self.resolution * math.hypot(di, dj)
            a_i = slice(0, nx_ - di)
            b_i = slice(di, nx_)
            a_j = slice(max(0, -dj), ny_ - max(0, dj))
            b_j = slice(max(0, dj), ny_ - max(0, -dj))
            both = free[a_i, a_j] & free[b_i, b_j]
            if di and dj:  # no corner cutting past an occupied cell
                both &= free[b_i, a_j] & free[a_i, b_j]
            w = length * (penalty[a_i, a_j] + penalty[b_i, b_j]) / 2
            ia, ja = np.nonzero(both)  # indices into the sliced arrays
            g.add_weighted_edges_from(
                zip(zip(ia.tolist(), (ja + a_j.start).tolist()),
                    zip((ia + di).tolist(), (ja + b_j.start).tolist()), w[ia, ja].tolist()))
        return g

    def cell(self, point: Sequence[float]) -> tuple[int, int]:
        """The grid cell containing ``point``."""
        i, j = np.floor((np.asarray(point[:2], dtype=float) - self.origin) / self.resolution
                        + 0.5).astype(int)
        return int(i), int(j)

    def _nearest_free(self, point: Sequence[float]) -> tuple[int, int]:
        i, j = self.cell(point)
        nx_, ny_ = self.shape
        if 0 <= i < nx_ and 0 <= j < ny_ and (i, j) in self.graph:
            return i, j
        nodes = np.array(list(self.graph.nodes)) if len(self.graph) else np.zeros((0, 2))
        if len(nodes) == 0:
            raise NoRoute(f"world {self.description.name!r} has no free space for a robot of "
                          f"radius {self.radius} m")
        d = ((self.origin + self.resolution * nodes - np.asarray(point[:2])) ** 2).sum(axis=1)
        k = int(np.argmin(d))
        if math.sqrt(d[k]) > 4 * (self.radius + self.clearance):
            raise NoRoute(f"point {list(point[:2])} is far from any free cell")
        return int(nodes[k, 0]), int(nodes[k, 1])

    def route(self, start: Sequence[float], goal: Sequence[float]) -> np.ndarray:
        """Waypoints ``(K, 2)`` from ``start`` to ``goal`` (both ``(x, y, ...)``), the exact
        goal last. Raises :class:`NoRoute` when they are not connected."""
        a, b = self._nearest_free(start), self._nearest_free(goal)

        def h(u, v):
            return self.resolution * math.hypot(u[0] - v[0], u[1] - v[1])

        try:
            cells = nx.astar_path(self.graph, a, b, heuristic=h, weight="weight")
        except nx.NetworkXNoPath:
            raise NoRoute(f"no route in {self.description.name!r} from {list(start[:2])} to "
                          f"{list(goal[:2])}") from None
        pts = self.origin + self.resolution * np.array(cells, dtype=float)
        return np.vstack([pts[1:] if len(pts) > 1 else pts, np.asarray(goal[:2], dtype=float)])

    def is_free(self, point: Sequence[float]) -> bool:
        i, j = self.cell(point)
        nx_, ny_ = self.shape
        return bool(0 <= i < nx_ and 0 <= j < ny_ and self.free[i, j])

    def segment_free(self, a: Sequence[float], b: Sequence[float]) -> bool:
        """Whether the straight segment ``a``–``b`` stays in the free space (sampled at
        half the grid resolution)."""
        a, b = np.asarray(a[:2], dtype=float), np.asarray(b[:2], dtype=float)
        n = max(2, int(np.ceil(np.linalg.norm(b - a) / (self.resolution / 2))) + 1)
        pts = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
        ij = np.floor((pts - self.origin) / self.resolution + 0.5).astype(int)
        nx_, ny_ = self.shape
        inside = (ij[:, 0] >= 0) & (ij[:, 0] < nx_) & (ij[:, 1] >= 0) & (ij[:, 1] < ny_)
        return bool(inside.all() and self.free[ij[:, 0], ij[:, 1]].all())
