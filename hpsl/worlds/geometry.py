"""Planar geometry on boxes, vectorised with numpy: ray casts and disc overlap.

These are the analytic answers the fake world uses and the DART world is tested
against. Boxes are taken in the horizontal plane at one height: a box counts when its
vertical extent covers that height (rays) or overlaps the robot's body (collisions).
"""

from __future__ import annotations

from typing import Sequence

import attrs
import numpy as np

from hpsl.worlds.description import Box


@attrs.frozen
class BoxSet:
    """Boxes packed into arrays for fast planar queries."""

    centers: np.ndarray   # (N, 2)
    half: np.ndarray      # (N, 2) half extents along each box's own axes
    cos: np.ndarray       # (N,)
    sin: np.ndarray       # (N,)
    zmin: np.ndarray      # (N,)
    zmax: np.ndarray      # (N,)

    @classmethod
    def of(cls, boxes: Sequence[Box]) -> "BoxSet":
        n = len(boxes)
        return cls(centers=np.array([b.center for b in boxes], dtype=float).reshape(n, 2),
                   half=np.array([b.size[:2] for b in boxes], dtype=float).reshape(n, 2) / 2,
                   cos=np.cos([b.yaw for b in boxes]).reshape(n),
                   sin=np.sin([b.yaw for b in boxes]).reshape(n),
                   zmin=np.array([b.z for b in boxes], dtype=float).reshape(n),
                   zmax=np.array([b.z + b.size[2] for b in boxes], dtype=float).reshape(n))

    def at_height(self, z: float) -> np.ndarray:
        """Mask of the boxes whose vertical extent covers height ``z``."""
        return (self.zmin <= z) & (z <= self.zmax)

    def overlapping(self, z0: float, z1: float) -> np.ndarray:
        """Mask of the boxes whose vertical extent overlaps ``[z0, z1]``."""
        return (self.zmin < z1) & (self.zmax > z0)


def ray_distances(boxes: BoxSet, origin: np.ndarray, angles: np.ndarray, reach: float,
                  height: float) -> np.ndarray:
    """Distance along each ray from ``origin`` to the first box it hits, ``inf`` if none
    within ``reach``; 0 for an origin inside a box. Slab method in each box's frame.

    Parameters
    ----------
    boxes
        The obstacles.
    origin
        ``(x, y)`` in the world frame.
    angles
        Ray directions in the world frame, radians, shape ``(R,)``.
    reach
        Longest distance that counts as a hit.
    height
        Height of the ray plane; boxes not covering it are ignored.
    """
    angles = np.asarray(angles, dtype=float)
    out = np.full(angles.shape, np.inf)
    mask = boxes.at_height(height)
    if not mask.any():
        return out
    c, s = boxes.cos[mask][:, None], boxes.sin[mask][:, None]
    o = np.asarray(origin, dtype=float)[:2] - boxes.centers[mask]     # (N, 2)
    ox = (c[:, 0] * o[:, 0] + s[:, 0] * o[:, 1])[:, None]              # (N, 1)
    oy = (-s[:, 0] * o[:, 0] + c[:, 0] * o[:, 1])[:, None]
    dxw, dyw = np.cos(angles)[None, :], np.sin(angles)[None, :]
    dx = c * dxw + s * dyw                                            # (N, R)
    dy = -s * dxw + c * dyw
    hx, hy = boxes.half[mask][:, 0:1], boxes.half[mask][:, 1:2]
    with np.errstate(divide="ignore", invalid="ignore"):
        tx1, tx2 = (-hx - ox) / dx, (hx - ox) / dx
        ty1, ty2 = (-hy - oy) / dy, (hy - oy) / dy
    # a ray parallel to a slab: inside it for all t, or never
    par_x = dx == 0
    inside_x = np.abs(ox) <= hx
    tx_lo = np.where(par_x, np.where(inside_x, -np.inf, np.inf), np.minimum(tx1, tx2))
    tx_hi = np.where(par_x, np.where(inside_x, np.inf, -np.inf), np.maximum(tx1, tx2))
    par_y = dy == 0
    inside_y = np.abs(oy) <= hy
    ty_lo = np.where(par_y, np.where(inside_y, -np.inf, np.inf), np.minimum(ty1, ty2))
    ty_hi = np.where(par_y, np.where(inside_y, np.inf, -np.inf), np.maximum(ty1, ty2))
    t_in = np.maximum(tx_lo, ty_lo)
    t_out = np.minimum(tx_hi, ty_hi)
    hit = (t_out >= np.maximum(t_in, 0.0)) & (t_in <= reach)
    t = np.where(hit, np.maximum(t_in, 0.0), np.inf)
    np.minimum(out, t.min(axis=0), out=out)
    return out


def disc_overlaps(boxes: BoxSet, center: np.ndarray, radius: float, z0: float,
                  z1: float) -> bool:
    """Whether a vertical cylinder (disc of ``radius`` at ``center``, heights ``z0``–``z1``)
    overlaps any box."""
    mask = boxes.overlapping(z0, z1)
    if not mask.any():
        return False
    c, s = boxes.cos[mask], boxes.sin[mask]
    d = np.asarray(center, dtype=float)[:2] - boxes.centers[mask]
    lx = c * d[:, 0] + s * d[:, 1]
    ly = -s * d[:, 0] + c * d[:, 1]
    h = boxes.half[mask]
    qx = np.clip(lx, -h[:, 0], h[:, 0])
    qy = np.clip(ly, -h[:, 1], h[:, 1])
    return bool(np.any((lx - qx) ** 2 + (ly - qy) ** 2 < radius * radius))
