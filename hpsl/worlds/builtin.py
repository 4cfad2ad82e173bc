"""The worlds hpsl ships, written as data (boxes, regions, starts)."""

from __future__ import annotations

import math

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


def _walls(segments: list[tuple[str, tuple[float, float], tuple[float, float]]],
           thickness: float, height: float) -> list[Box]:
    return [wall(name, a, b, thickness, height) for name, a, b in segments]


def apartment() -> WorldDescription:
    """The apartment of Paper VII, reconstructed from its behaviors (SPEC section 6).

    12 x 8 m. West: the bedroom with the bed (area 3) in the north-west; below its door
    the junction (area 6), with the small hallway room (area 7) to its west; from the
    junction the corridor (area 5) leads east into the living room (x 6–12), where the
    dining table with four chairs stands in the middle, the kitchen counter (area 2 in
    front of it) along the south wall and the TV (area 1 in front of it) along the
    north wall; area 8 is the passage between the table and the TV side, area 4 a
    second start in the living room's south-east, area 10 a start in its north-west.
    The closed block south of the corridor is not part of the apartment.
    """
    t, h = 0.1, 2.2
    segments = [
        # outer walls
        ("outer_south", (0.0, 0.0), (12.0, 0.0)),
        ("outer_north", (0.0, 8.0), (12.0, 8.0)),
        ("outer_west", (0.0, 0.0), (0.0, 8.0)),
        ("outer_east", (12.0, 0.0), (12.0, 8.0)),
        # bedroom: south wall with a door at x 2.6-3.6, east wall at x 4
        ("bedroom_south_w", (0.0, 5.0), (2.6, 5.0)),
        ("bedroom_south_e", (3.6, 5.0), (4.0, 5.0)),
        ("bedroom_east", (4.0, 4.4), (4.0, 8.0)),
        # hallway room (area 7): east wall at x 2.2 with an opening at y 2.8-4.0
        ("hallway_south", (0.0, 1.5), (2.2, 1.5)),
        ("hallway_east_s", (2.2, 1.5), (2.2, 2.8)),
        ("hallway_east_n", (2.2, 4.0), (2.2, 5.0)),
        # corridor (area 5) from the junction to the living room, 1.6 m wide
        ("corridor_north", (4.0, 4.4), (6.0, 4.4)),
        ("corridor_south", (2.2, 2.8), (6.0, 2.8)),
        # living room's west wall, open where the corridor enters
        ("living_west_s", (6.0, 0.0), (6.0, 2.8)),
        ("living_west_n", (6.0, 4.4), (6.0, 8.0)),
    ]
    boxes = _walls(segments, t, h)
    boxes += [
        Box("bed", (1.1, 6.9), (2.0, 1.6, 0.5), kind="furniture"),
        Box("nightstand", (2.4, 7.7), (0.4, 0.4, 0.5), kind="furniture"),
        Box("wardrobe", (0.35, 5.6), (0.6, 1.0, 2.0), kind="furniture"),
        Box("hallway_shelf", (0.3, 2.3), (0.5, 1.2, 1.5), kind="furniture"),
        Box("dining_table", (9.0, 4.0), (1.6, 0.9, 0.75), kind="furniture"),
        Box("chair_sw", (8.5, 3.25), (0.45, 0.45, 0.9), kind="furniture"),
        Box("chair_se", (9.5, 3.25), (0.45, 0.45, 0.9), kind="furniture"),
        Box("chair_nw", (8.5, 4.75), (0.45, 0.45, 0.9), kind="furniture"),
        Box("chair_ne", (9.5, 4.75), (0.45, 0.45, 0.9), kind="furniture"),
        Box("kitchen_counter", (9.25, 0.35), (3.5, 0.6, 0.9), kind="furniture"),
        Box("fridge", (11.6, 0.4), (0.7, 0.7, 1.8), kind="furniture"),
        Box("tv_bench", (9.0, 7.75), (1.4, 0.4, 0.6), kind="furniture"),
        Box("sofa", (11.5, 6.4), (0.9, 2.0, 0.8), kind="furniture"),
        Box("armchair", (11.5, 4.0), (0.8, 0.8, 0.8), kind="furniture"),
    ]
    regions = [
        Region("1", (8.4, 6.5), (9.6, 7.3), "TV"),
        Region("2", (8.4, 1.1), (9.6, 1.9), "kitchen"),
        Region("3", (2.2, 6.2), (3.4, 7.4), "bed"),
        Region("4", (10.4, 1.8), (11.5, 2.9), "living room start"),
        Region("5", (4.4, 3.0), (5.6, 4.2), "corridor"),
        Region("6", (2.5, 3.0), (3.7, 4.4), "junction"),
        Region("7", (0.8, 2.9), (1.9, 4.3), "hallway room"),
        Region("8", (8.4, 5.4), (9.6, 6.2), "passage between table and TV"),
        Region("10", (6.5, 6.4), (7.5, 7.4), "test case 10 start"),
    ]
    starts = [
        StartPose("2", (9.0, 1.5, math.pi / 2)),
        StartPose("3", (2.8, 6.8, -math.pi / 2)),
        StartPose("4", (10.95, 2.35, math.pi / 2)),
        StartPose("5", (5.0, 3.6, 0.0)),
        StartPose("6", (3.1, 3.7, 0.0)),
        StartPose("7", (1.35, 3.6, 0.0)),
        StartPose("10", (7.0, 6.9, 0.0)),
    ]
    return WorldDescription(name="apartment", bounds=(0.0, 0.0, 12.0, 8.0), boxes=boxes,
                            regions=regions, starts=starts)


def corridor() -> WorldDescription:
    """The load-transport-unload arena of Paper IV, at Khepera scale (metres).

    A 0.14 m wide corridor runs north from the start to a dead end where the object is
    loaded (area ``load``); at its south end it turns east (area ``turn``) into a second
    corridor that opens into a small unloading bay (areas ``unload``, in its north-east
    corner, and ``pile``, south of it, where unloaded objects are pushed).
    """
    t, h = 0.02, 0.06
    w = 0.14  # corridor width: 3.5 cm between the Khepera's rim and each wall
    segments = [
        # north-south corridor, x in [0, w], y in [0, 1.2]
        ("ns_west", (0.0, 0.0), (0.0, 1.2)),
        ("ns_east", (w, w), (w, 1.2)),
        ("ns_end", (0.0, 1.2), (w, 1.2)),
        # east-west corridor, y in [0, w], x in [0, 0.9]
        ("ew_south", (0.0, 0.0), (0.9, 0.0)),
        ("ew_north", (w, w), (0.9, w)),
        # unloading bay, x in [0.9, 1.2], y in [-0.25, w]
        ("bay_north", (0.9, w), (1.2, w)),
        ("bay_east", (1.2, -0.25), (1.2, w)),
        ("bay_south", (0.9, -0.25), (1.2, -0.25)),
        ("bay_west", (0.9, -0.25), (0.9, 0.0)),
    ]
    boxes = _walls(segments, t, h)
    regions = [
        Region("start", (0.02, 0.35), (0.12, 0.5), "start"),
        Region("load", (0.02, 1.0), (0.12, 1.08), "loading position"),
        Region("turn", (0.0, 0.0), (w, w), "corner"),
        Region("unload", (1.06, 0.0), (1.18, 0.12), "unloading corner"),
        Region("pile", (1.0, -0.23), (1.18, -0.05), "pile of unloaded objects"),
    ]
    starts = [StartPose("start", (0.07, 0.42, math.pi / 2)),
              StartPose("back", (0.07, 0.9, -math.pi / 2)),
              StartPose("east", (0.5, 0.07, 0.0))]
    return WorldDescription(name="corridor", bounds=(-0.05, -0.3, 1.25, 1.25), boxes=boxes,
                            regions=regions, starts=starts)
