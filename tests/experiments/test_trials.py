"""Trials: judging a run, drawing starts, and the same records for any worker count and engine."""

import json
import math

import numpy as np
import pytest

from hpsl.experiments.trials import (UNDECIDED, Goal, Trial, context_segments, demonstrate, draw_starts,
                                     judge, run_trial, run_trials)
from hpsl.worlds.builtin import apartment


@pytest.fixture(scope="module")
def flat():
    return apartment()


def _poses(*points, repeat=1):
    return np.array([[x, y, 0.0] for x, y in points for _ in range(repeat)], dtype=float)


def test_judge_counts_arrivals_after_leaving_and_checks_via_and_avoid(flat):
    # kitchen (2) -> out -> 8 -> back to 2 and stand: Serve's lap
    lap = _poses((9.0, 1.5), (9.0, 2.4), (7.6, 3.0), (9.0, 5.8), (10.4, 3.0), (9.0, 1.5), repeat=50)
    rec = judge(flat, lap, Goal("2", via=("8",)))
    assert rec["regions"] == [{"region": "2", "tick": 0}, {"region": "8", "tick": 150}]
    assert [a["region"] for a in rec["arrivals"]] == ["8", "2"]
    assert rec["goal_reached"] and rec["goal_tick"] == 250
    assert rec["stopped_at_goal"] and rec["moved_at_end"] == 0.0 and rec["end_region"] == "2"
    # the same lap does not reach the kitchen "the demonstrated way" (it passed 8)
    assert judge(flat, lap, Goal("2", avoid=("8",)))["goal_reached"] is False
    # without via, the first return to 2 counts
    assert judge(flat, lap, Goal("2"))["goal_tick"] == 250
    # wobbling over the edge of the start region is no arrival
    wobble = _poses((9.0, 1.5), (9.0, 2.0), (9.0, 1.8), (9.0, 2.0), (9.0, 1.8), repeat=10)
    assert judge(flat, wobble, Goal("2"))["arrivals"] == []


def test_stopped_needs_standing_still_in_the_goal(flat):
    moving = np.array([[9.0 + 0.01 * math.sin(t), 6.9, 0.0] for t in range(60)])
    start = _poses((9.0, 4.9), repeat=20)  # north of the table, outside 1 and 8? 8 is y 5.4-6.2
    path = np.vstack([_poses((10.9, 2.3), repeat=5), start, moving])
    rec = judge(flat, path, Goal("1"))
    assert rec["goal_reached"] and not rec["stopped_at_goal"]  # 40 ticks of 1 cm jiggles: 0.3 m
    rec = judge(flat, np.vstack([path, _poses((9.0, 6.9), repeat=40)]), Goal("1"))
    assert rec["stopped_at_goal"]


def test_context_segments_run_lengths_and_undecided():
    lam = np.array([[0.5, 0.5], [0.5, 0.5 + 1e-7], [0.6, 0.4], [0.7, 0.3], [0.2, 0.8]])
    assert context_segments(lam, ("A", "B")) == [[UNDECIDED, 0, 2], ["A", 2, 2], ["B", 4, 1]]
    assert context_segments(np.ones((3, 1)), ("all",)) == [["all", 0, 3]]
    with pytest.raises(ValueError, match="does not fit"):
        context_segments(lam, ("A",))


def test_draw_starts_are_free_inside_seeded_and_respect_exclude(flat):
    from hpsl.worlds.geometry import BoxSet, disc_overlaps

    a = draw_starts(flat, "3", 20, seed=4, heading=-math.pi / 2, jitter=0.2)
    assert a == draw_starts(flat, "3", 20, seed=4, heading=-math.pi / 2, jitter=0.2)
    assert a != draw_starts(flat, "3", 20, seed=5, heading=-math.pi / 2, jitter=0.2)
    boxes = BoxSet.of(flat.boxes)
    region = flat.region("3")
    for x, y, yaw in a:
        assert region.contains(x, y) and not disc_overlaps(boxes, (x, y), 0.4, 0.0, 1.0)
        assert abs(yaw + math.pi / 2) < 1.0
    whole = flat.region("5")
    b = draw_starts(flat, [whole, "6"], 30, seed=1, exclude=("6",))
    assert all(whole.contains(x, y) for x, y, _ in b)
    with pytest.raises(KeyError, match="nowhere"):
        draw_starts(flat, "nowhere", 1, seed=0)
    with pytest.raises(ValueError, match="positive int"):
        draw_starts(flat, "3", 0, seed=0)


def test_draw_starts_keep_their_distance_from_a_region(flat):
    from hpsl.experiments.trials import _region_distance

    goal = flat.region("6")
    near = [p for p in draw_starts(flat, flat.region("5"), 200, seed=2) if _region_distance(goal, p[0], p[1]) < 1.0]
    assert near  # without the rule some starts lie within 1 m of area 6
    kept = draw_starts(flat, flat.region("5"), 200, seed=2, keep_away=[("6", 1.0)])
    assert min(_region_distance(goal, x, y) for x, y, _ in kept) >= 1.0
    assert _region_distance(goal, *goal.center) == 0.0
    assert _region_distance(goal, goal.max[0] + 3.0, goal.max[1] + 4.0) == pytest.approx(5.0)


def test_trial_checks_its_input(totv_stack, flat):
    with pytest.raises(ValueError, match="sim must be"):
        Trial(str(totv_stack), flat.to_json(), "4", seed=0, ticks=10, sim="mujoco")
    with pytest.raises(ValueError, match="ticks must be a positive int"):
        Trial(str(totv_stack), flat.to_json(), "4", seed=0, ticks=0)
    with pytest.raises(ValueError, match="area name or a pose"):
        Trial(str(totv_stack), flat.to_json(), (1.0, 2.0), seed=0, ticks=10)
    with pytest.raises(TypeError, match="world must be a WorldDescription"):
        Trial(str(totv_stack), "apartment", "4", seed=0, ticks=10)
    with pytest.raises(TypeError, match="goal must be a Goal"):
        Trial(str(totv_stack), flat, "4", seed=0, ticks=10, goal="1")
    assert Trial(str(totv_stack), flat, "4", seed=0, ticks=10).world == flat.to_json()
    with pytest.raises(KeyError, match="no region 'nowhere'"):
        run_trial(Trial(str(totv_stack), flat.to_json(), "4", seed=0, ticks=10, goal=Goal("nowhere"), sim="fake"))
    with pytest.raises(FileNotFoundError, match="no stack file"):
        run_trials([Trial("missing.npz", flat.to_json(), "4", seed=0, ticks=10, sim="fake")])
    with pytest.raises(ValueError, match="workers must be a positive int"):
        run_trials([Trial(str(totv_stack), flat.to_json(), "4", seed=0, ticks=10, sim="fake")], workers=0)
    with pytest.raises(ValueError, match="engine must be one of"):
        run_trials([Trial(str(totv_stack), flat.to_json(), "4", seed=0, ticks=10, sim="fake")], engine="dask")


def _trials(stack, flat):
    return [Trial(str(stack), flat.to_json(), start, seed=s, ticks=150, goal=Goal("1"), sim="fake", case="t")
            for s, start in enumerate(["4", "6", (10.9, 2.3, 1.5), "2"])]


def test_records_are_json_and_identical_for_one_and_two_workers(totv_stack, flat):
    trials = _trials(totv_stack, flat)
    lines = []
    one = run_trials(trials, workers=1, progress=lines.append)
    two = run_trials(trials, workers=2, progress=None)
    assert json.dumps(one) == json.dumps(two)
    assert lines[-1].startswith("  trials 4/4 done (")
    rec = one[0]
    assert rec["stack"] == "totv.npz" and rec["start"] == "4" and rec["start_pose"] == [10.95, 2.35, 1.5708]
    assert rec["regions"][0] == {"region": "4", "tick": 0}
    assert len(rec["path"]) == 16 and rec["path"][0] == rec["start_pose"]  # every 10th of 150, and the last
    assert sum(n for _, _, n in rec["contexts"]["context"]) == 150
    assert rec["ticks"] == 150
    assert all(0 <= r["coverage"] <= 1 for r in one) and max(r["coverage"] for r in one) > 0.5
    assert one[2]["start"] == [10.9, 2.3, 1.5]
    # different seeds differ (sensor noise), the same trial again is the same
    assert one[0]["path"] != one[1]["path"]
    assert json.dumps(run_trial(trials[0])) == json.dumps(one[0])


def test_any_executor_gives_the_same_records(totv_stack, flat):
    from concurrent.futures import ThreadPoolExecutor

    trials = _trials(totv_stack, flat)[:2]
    with ThreadPoolExecutor(2) as pool:
        threaded = run_trials(trials, executor=pool, progress=None)
    assert json.dumps(threaded) == json.dumps(run_trials(trials, workers=1, progress=None))


def test_ray_local_gives_the_same_records(totv_stack, flat):
    ray = pytest.importorskip("ray")
    trials = _trials(totv_stack, flat)[:2]
    try:
        ray_records = run_trials(trials, workers=2, engine="ray", progress=None)
        assert ray.is_initialized()  # kept for the next phase
        again = run_trials(trials[:1], workers=2, engine="ray", progress=None)
    finally:
        ray.shutdown()
    assert json.dumps(ray_records) == json.dumps(run_trials(trials, workers=1, progress=None))
    assert json.dumps(again) == json.dumps(ray_records[:1])


def test_parallel_demonstrations_are_the_serial_ones():
    from hpsl.teacher import Teacher, apartment_behaviors
    from hpsl.worlds import FakeWorld

    behaviors = {k: v for k, v in apartment_behaviors().items() if k in ("ToTV", "Wake")}
    one = demonstrate(behaviors, 2, seed=3, sim="fake", workers=1, progress=None)
    two = demonstrate(behaviors, 2, seed=3, sim="fake", workers=2, progress=None)
    teacher = Teacher(FakeWorld(apartment(), seed=3), seed=3)
    serial = [d for b in behaviors.values() for d in teacher.demonstrations(b, n=2)]
    assert [d.label for d in one] == ["ToTV", "ToTV", "Wake", "Wake"]
    for a, b, c in zip(one, two, serial):
        assert np.array_equal(a.events, b.events) and np.array_equal(a.events, c.events)
        assert a.step_labels == c.step_labels


def test_stacks_trained_in_workers_are_the_ones_trained_here(tmp_path):
    from hpsl.demos import save_demonstrations
    from hpsl.experiments._common import StackJob, train_stacks
    from hpsl.stack import Stack
    from hpsl.teacher import apartment_behaviors

    behaviors = {k: v for k, v in apartment_behaviors().items() if k in ("ToTV", "Wake")}
    demo_file = save_demonstrations(tmp_path / "demos.npz", demonstrate(behaviors, 1, seed=0, sim="fake",
                                                                         workers=1, progress=None))
    builder = "hpsl.experiments.control_recognition:case_stack"
    infos = {}
    for workers in (1, 2):
        jobs = [StackJob(builder, {"contexts": "one", "clamp": None, "seed": 0}, str(demo_file), ("ToTV", "Wake"),
                         str(tmp_path / f"w{workers}" / "merged.npz"), relabel="ToTV+Wake"),
                StackJob(builder, {"contexts": "separate", "clamp": None, "seed": 0}, str(demo_file),
                         ("ToTV", "Wake"), str(tmp_path / f"w{workers}" / "separate.npz"))]
        (tmp_path / f"w{workers}").mkdir()
        infos[workers] = train_stacks(jobs, workers=workers, engine="process", echo=lambda s: None)
    assert infos[1] == infos[2]
    assert infos[1][0]["labels"] == ["ToTV+Wake"] and infos[1][1]["labels"] == ["ToTV", "Wake"]
    for name in ("merged", "separate"):
        a, b = Stack.load(tmp_path / "w1" / f"{name}.npz"), Stack.load(tmp_path / "w2" / f"{name}.npz")
        assert a.snapshot().keys() == b.snapshot().keys()
        la, lb = a.state("observation").learned(), b.state("observation").learned()
        assert la[0] == lb[0] and la[1].keys() == lb[1].keys()
        assert all(np.array_equal(la[1][k], lb[1][k]) for k in la[1])


def test_a_start_near_the_goal_arrives_by_entering_it_from_outside(flat):
    """Arrival is entering a region from outside it: a start 0.4 m from the TV area that
    drives straight in reaches it (no need to have been 1 m from the start first)."""
    drive_in = _poses(*[(10.0 - 0.02 * k, 6.9) for k in range(30)], (9.3, 6.9), repeat=2)
    rec = judge(flat, np.vstack([drive_in, _poses((9.3, 6.9), repeat=40)]), Goal("1"))
    assert rec["arrivals"][0]["region"] == "1" and rec["goal_reached"] and rec["stopped_at_goal"]
    # re-entering the start region is no arrival until the robot has been 1 m from its start
    out_and_in = _poses((9.0, 1.5), (9.0, 2.2), (9.0, 1.5), repeat=5)
    assert judge(flat, out_and_in, Goal("2"))["arrivals"] == []
    far_and_back = _poses((9.0, 1.5), (9.0, 2.2), (9.0, 2.7), (9.0, 1.5), repeat=5)
    assert judge(flat, far_and_back, Goal("2"))["goal_tick"] == 15
