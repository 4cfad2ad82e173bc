"""The worlds hpsl ships, written as data (boxes, regions, starts)."""

from __future__ import annotations

from hpsl.worlds.description import Box, Region, StartPose, WorldDescription, wall


def room(width: float = 6.0, depth: float = 4.0, thickness: float = 0.1,
         height: float = 2.0) -> WorldDescription:
    """An empty rectangular room ``width`` x ``depth`` metres, inner walls at
    ``x = 0, width`` and ``y = 0, depth``; one start in the middle facing +x."""
    t = thickness / 2
    r = min(0.5, width / 4, depth / 4)
    boxes = [wall("wall_south", (0, -t), (width, -t), thickness, height),
             wall("wall_north", (0, depth + t), (width, depth + t), thickness, height),
             wall("wall_west", (-t, 0), (-t, depth), thickness, height),
             wall("wall_east", (width + t, 0), (width + t, depth), thickness, height)]
    return WorldDescription(name="room", bounds=(-thickness, -thickness, width + thickness,
                                                   depth + thickness),
                            boxes=boxes,
                            regions=[Region("middle", (width / 2 - r, depth / 2 - r),
                                            (width / 2 + r, depth / 2 + r), "middle")],
                            starts=[StartPose("middle", (width / 2, depth / 2, 0.0))])
