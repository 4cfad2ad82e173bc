"""World descriptions: validation with clear errors, JSON round trip, the shipped worlds."""

import json
import math

import pytest

from hpsl.robots import KheperaLike, KompaiLike
from hpsl.worlds import (Box, FakeWorld, Region, StartPose, WorldDescription,
                         WorldDescriptionError, apartment, corridor, room, wall)


def _good():
    return {"format": "hpsl-world", "version": 1, "name": "w", "bounds": [0, 0, 4, 3],
            "boxes": [{"name": "crate", "center": [2, 1], "size": [0.5, 0.5, 0.5]}],
            "regions": [{"name": "goal", "min": [3, 2], "max": [3.5, 2.5], "label": "goal"}],
            "starts": [{"name": "s", "pose": [1, 1, 0]}]}


def test_json_round_trip_is_exact(tmp_path):
    desc = apartment()
    path = desc.save(tmp_path / "apartment.json")
    assert WorldDescription.load(path) == desc
    assert WorldDescription.from_json(json.loads(json.dumps(desc.to_json()))) == desc


def test_a_good_description_loads_with_defaults():
    desc = WorldDescription.from_json(_good())
    assert desc.boxes[0] == Box("crate", (2.0, 1.0), (0.5, 0.5, 0.5), yaw=0.0, z=0.0,
                                kind="wall")
    assert desc.region("goal").center == (3.25, 2.25)
    assert desc.region_at(3.2, 2.2) == "goal" and desc.region_at(0.5, 0.5) is None


def _edit(path, value):
    obj = _good()
    target = obj
    for key in path[:-1]:
        target = target[key]
    if value is KeyError:
        del target[path[-1]]
    else:
        target[path[-1]] = value
    return obj


@pytest.mark.parametrize("path, value, message", [
    (("format",), "other", "world.format must be 'hpsl-world'"),
    (("version",), 7, "version 7 is not supported"),
    (("bounds",), [0, 0, 4], r"world.bounds must be a list of 4 numbers"),
    (("bounds",), [4, 0, 0, 3], "min < max"),
    (("boxes", 0, "size"), [0.5, -1, 0.5], r"boxes\[0\].size must hold positive numbers"),
    (("boxes", 0, "center"), [1, "x"], r"boxes\[0\].center must hold finite numbers"),
    (("boxes", 0, "kind"), "lava", r"boxes\[0\].kind must be one of"),
    (("boxes", 0, "colour"), "red", r"boxes\[0\] has unknown field\(s\) \['colour'\]"),
    (("boxes", 0, "name"), KeyError, r"boxes\[0\] is missing \['name'\]"),
    (("boxes", 0, "z"), -1, r"boxes\[0\].z must be >= 0"),
    (("regions", 0, "max"), [2, 2], r"regions\[0\]: min \[3.0, 2.0\] must be below max"),
    (("regions", 0, "min"), [-9, 2], "region 'goal' lies outside the bounds"),
    (("starts", 0, "pose"), [2, 1, 0], "start 's' at .* lies inside box 'crate'"),
    (("starts", 0, "pose"), [9, 1, 0], "start 's' at .* lies outside the bounds"),
    (("starts", 0, "pose"), [1, 1, float("nan")], r"starts\[0\].pose must hold finite"),
    (("boxes",), {"a": 1}, "world.boxes must be a list"),
])
def test_bad_descriptions_say_what_is_wrong(path, value, message):
    with pytest.raises(WorldDescriptionError, match=message):
        WorldDescription.from_json(_edit(path, value))


def test_duplicate_names_are_refused():
    obj = _good()
    obj["boxes"].append(dict(obj["boxes"][0], center=[3, 0.5]))
    with pytest.raises(WorldDescriptionError, match="two boxes are named 'crate'"):
        WorldDescription.from_json(obj)


def test_bad_files_name_the_file(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(WorldDescriptionError, match="bad.json is not valid JSON"):
        WorldDescription.load(bad)
    wrong = tmp_path / "wrong.json"
    wrong.write_text(json.dumps(_edit(("boxes", 0, "size"), [1, 1])))
    with pytest.raises(WorldDescriptionError, match=r"wrong.json: boxes\[0\].size"):
        WorldDescription.load(wrong)


def test_unknown_names_list_the_known_ones():
    desc = apartment()
    with pytest.raises(KeyError, match="no region '99'.*'1', '2'"):
        desc.region("99")
    with pytest.raises(KeyError, match="no start or region 'attic'"):
        desc.resolve_start("attic")


def test_wall_helper_spans_its_segment():
    w = wall("w", (0.0, 0.0), (0.0, 2.0), thickness=0.2)
    assert w.center == (0.0, 1.0) and w.size[:2] == (2.2, 0.2)
    assert w.yaw == pytest.approx(math.pi / 2)
    with pytest.raises(WorldDescriptionError, match="zero length"):
        wall("w", (1, 1), (1, 1))


def test_apartment_has_the_paper_vii_areas_and_usable_starts():
    desc = apartment()
    assert {r.name for r in desc.regions} == {"1", "2", "3", "4", "5", "6", "7", "8", "10"}
    assert desc.region("1").label == "TV" and desc.region("2").label == "kitchen"
    assert {b.name for b in desc.boxes} >= {"dining_table", "chair_sw", "chair_se", "chair_nw",
                                            "chair_ne", "bed", "tv_bench", "kitchen_counter"}
    for s in desc.starts:  # every start fits the Kompai-like robot
        FakeWorld(desc, robot=KompaiLike(), start=s.name)
        assert desc.region_at(*s.pose[:2]) == s.name


def test_corridor_world_fits_the_khepera():
    desc = corridor()
    assert {"load", "turn", "unload", "pile", "start"} <= {r.name for r in desc.regions}
    for s in desc.starts:
        FakeWorld(desc, robot=KheperaLike(), start=s.name)


def test_room_is_closed():
    desc = room(3.0, 2.0)
    w = FakeWorld(desc, robot=KompaiLike(range_noise=0.0), start=(1.5, 1.0, 0.0))
    assert w.observe().max() <= math.hypot(1.5, 1.0) + 1e-9


@pytest.mark.parametrize("make, match", [
    (lambda: Box("b", (1, 1), (1, -1, 1)), r"box 'b'\.size must hold positive"),
    (lambda: Box("b", (1, 1), (0.0, 1, 1)), r"box 'b'\.size must hold positive"),
    (lambda: Box("b", (math.nan, 1), (1, 1, 1)), r"box 'b'\.center must hold finite"),
    (lambda: Box("b", (1, 1), (1, 1)), r"box 'b'\.size must be a list of 3"),
    (lambda: Box("b", (1, 1), (1, 1, 1), kind="lava"), r"box 'b'\.kind must be one of"),
    (lambda: Box("b", (1, 1), (1, 1, 1), z=-0.1), r"box 'b'\.z must be >= 0"),
    (lambda: Box("", (1, 1), (1, 1, 1)), r"\.name must be a non-empty string"),
    (lambda: Region("r", (3, 3), (1, 1)), r"region 'r': min .* must be below max"),
    (lambda: Region("r", (0, 0), (1, 1), label=3), r"region 'r'\.label must be a string"),
    (lambda: StartPose("s", (1, 1, math.nan)), r"start 's'\.pose must hold finite"),
    (lambda: WorldDescription("w", (0, 0, 5, 5), boxes=["wall"]), r"boxes\[0\] must be a Box"),
    (lambda: WorldDescription("w", (0, 0, math.nan, 5)), r"bounds must hold finite"),
])
def test_python_constructors_validate_like_json(make, match):
    with pytest.raises(WorldDescriptionError, match=match):
        make()


def test_python_built_parts_equal_their_json_round_trip():
    box = Box("b", (1, 2), (1, 1, 1), yaw=0, kind="furniture")  # ints become floats
    assert box.center == (1.0, 2.0) and isinstance(box.yaw, float)
    assert Box.from_json(box.to_json()) == box


def test_non_utf8_world_file_names_the_file(tmp_path):
    path = tmp_path / "bad.json"
    path.write_bytes(b"\xff\xfe{}")
    with pytest.raises(WorldDescriptionError, match=r"bad\.json is not a UTF-8 text file"):
        WorldDescription.load(path)
