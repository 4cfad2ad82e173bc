"""fuzzy-vs-discrete, khepera-tasks, hierarchy (their --quick forms, run for real) and the manual tour."""

import json
import math

import numpy as np
import pytest

from hpsl.experiments import EXPERIMENTS, run_experiment
from hpsl.experiments.report import read_trials


def test_the_new_experiments_are_registered():
    assert {"fuzzy-vs-discrete", "khepera-tasks", "hierarchy"} <= set(EXPERIMENTS)


def test_fuzzy_vs_discrete_quick(tmp_path):
    from hpsl.experiments.fuzzy_vs_discrete import SCALES_QUICK, evaluate_fold

    lines = []
    result = run_experiment("fuzzy-vs-discrete", quick=True, workers=2, out=tmp_path, echo=lines.append)
    rows = result["rows"]
    assert [(r["learner"], r["scale"]) for r in rows] == [(lr, s) for lr in ("FPSL", "DPSL") for s in SCALES_QUICK]
    for learner in ("FPSL", "DPSL"):
        rs = [r for r in rows if r["learner"] == learner]
        assert all(r["folds"] == 4 for r in rs)
        # coarser widths cover more of the held-out steps, and err more where they predict
        assert rs[0]["coverage"] < rs[-1]["coverage"] and rs[-1]["coverage"] > 0.9
        assert rs[0]["error"] < rs[-1]["error"]
    records = read_trials(tmp_path / "trials.jsonl")
    assert len(records) == 2 * len(SCALES_QUICK) * 4 and records == result["records"]
    assert all(0 <= r["covered"] <= r["steps"] for r in records)
    # the same fold evaluated again, here in this process, gives the same record
    demo_file = str(tmp_path / "demonstrations.npz")
    for learner in ("FPSL", "DPSL"):
        again = evaluate_fold((demo_file, learner, SCALES_QUICK[1], 2))
        assert again == next(r for r in records if r["learner"] == learner and r["scale"] == SCALES_QUICK[1]
                             and r["held_out"] == 2)
    config = json.loads((tmp_path / "config.json").read_text())["parameters"]
    assert config["scales"] == list(SCALES_QUICK) and config["alpha_hat"] == 0.9
    table = (tmp_path / "table.md").read_text()
    assert "| FPSL " in table and "| DPSL " in table and "FPSL lower error at equal coverage" in table
    assert any(line.startswith("# Paper VI figure 2") for line in lines)
    with pytest.raises(ValueError, match="learner must be one of"):
        evaluate_fold((demo_file, "kNN", 1.0, 0))
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return
    assert (tmp_path / "error-vs-coverage.png").stat().st_size > 10_000
    assert (tmp_path / "paper-figure-2.png").is_file()


@pytest.fixture(scope="module")
def two_context_stack(tmp_path_factory):
    from hpsl.experiments import apartment_stack
    from hpsl.teacher import Teacher, apartment_behaviors
    from hpsl.worlds import FakeWorld
    from hpsl.worlds.builtin import apartment

    teacher = Teacher(FakeWorld(apartment(), seed=0), seed=0)
    behaviors = apartment_behaviors()
    demos = teacher.demonstrations(behaviors["ToTV"], n=1) + teacher.demonstrations(behaviors["Wake"], n=1)
    path = tmp_path_factory.mktemp("stacks") / "totv-wake.npz"
    apartment_stack().train(demos).save(path)
    return path


def test_the_manual_tour_visits_the_behaviors_and_is_plotted(tmp_path, two_context_stack):
    from hpsl.experiments.control_recognition import TOUR_NONE, manual_tour, tour_behavior
    from hpsl.experiments.report import RunFolder, plots_available

    labels = [s.label for s in tour_behavior().script]
    assert labels[0] == "ToKitchen" and labels[1] == TOUR_NONE and labels[-1] == "ToTV"
    folder = RunFolder(tmp_path, "control-recognition", echo=lambda _: None)
    plots = plots_available(None)
    lines = []
    tour = manual_tour(folder, two_context_stack, sim="fake", seed=0, echo=lines.append, plots=plots)
    assert [leg[0] for leg in tour["legs"]] == ["ToKitchen", TOUR_NONE, "Wake", "ToTV", "Serve", "ToTV"]
    assert sum(leg[2] for leg in tour["legs"]) == tour["ticks"] > 1000
    # judged on the Wake and ToTV legs, the behaviors this stack knows
    assert 0 < tour["right_share"] < 1 and 0 < tour["recognition_error"] < 1
    assert any("manual tour" in line for line in lines)
    from hpsl.demos import load_demonstrations

    (saved,) = load_demonstrations(tmp_path / "tour.npz")
    assert saved.label == "tour" and len(saved.events) == tour["ticks"]
    if plots:
        assert (tmp_path / "tour-responsibility.png").stat().st_size > 10_000


def _stand(world, ticks):
    for _ in range(ticks):
        world.step(np.zeros(2))


def test_the_teacher_in_the_loop_loads_unloads_and_the_parcel_is_pushed():
    from hpsl.experiments.khepera_tasks import TaskWorld, _world
    from hpsl.robots import KheperaLike

    world = TaskWorld(_world("fake", 0), load=True, unload=True)
    world.reset(seed=0, start=(0.07, 1.04, math.pi / 2))  # at the loading position, facing the parcel
    assert [b.name for b in world.objects] == ["parcel"] and not world.loaded
    _stand(world, 14)
    assert world.log["loaded"] is None  # not yet 1.5 s
    _stand(world, 1)
    assert world.log["loaded"] == 15 and world.objects == () and world.loaded
    # standing in the unloading corner loaded: the parcel is put 6 cm to the right
    world.env.reset(start=(1.12, 0.07, 0.0))
    _stand(world, 15)
    assert world.log["placed"] is not None
    assert world.log["parcel"] == pytest.approx([1.12, 0.01], abs=1e-6)
    # turn to face it (south), then drive forward: the parcel moves along
    robot = KheperaLike()
    for _ in range(200):
        if abs(world.pose[2] + math.pi / 2) < 0.05:
            break
        world.step(robot.from_unicycle(0.0, -1.0))
    before = world.log["parcel"][1]
    for _ in range(20):
        world.step(robot.from_unicycle(0.03, 0.0))
    assert world.log["pushed"] > 0.04 and world.log["parcel"][1] < before - 0.04
    # a robot that never stood at the parcel does not get it loaded
    other = TaskWorld(_world("fake", 0), load=True, unload=False)
    other.reset(seed=0, start=(0.07, 0.42, math.pi / 2))
    _stand(other, 30)
    assert other.log["loaded"] is None


def test_khepera_tasks_quick(tmp_path):
    result = run_experiment("khepera-tasks", quick=True, workers=2, out=tmp_path, echo=lambda _: None)
    rows = {r["task"]: r for r in result["rows"]}
    assert list(rows) == ["1", "2", "3", "4"]
    for r in rows.values():
        assert r["runs"] == 2 and 0 <= r["success"] <= 2 and r["library_size"] > 0
    # task 4 learns everything the other three do, and the whole task too
    assert rows["4"]["demonstrations"] == sum(rows[t]["demonstrations"] for t in "123") + 1
    records = read_trials(tmp_path / "trials.jsonl")
    assert records == result["records"] and len(records) == 8
    assert all(r["stack"] == f"task-{r['task']}.npz" for r in records)
    config = json.loads((tmp_path / "config.json").read_text())["parameters"]
    assert len(config["starts"]["1"]) == 2 and config["teacher"].startswith("Imperfection(levels=4)")
    assert "| 4    | load-transport-unload" in (tmp_path / "table.md").read_text()


def test_hierarchy_quick(tmp_path):
    result = run_experiment("hierarchy", quick=True, workers=2, out=tmp_path, echo=lambda _: None)
    rows = {r["depth"]: r for r in result["rows"]}
    assert list(rows) == [1, 2, 3]
    assert rows[1]["recognition"] == {}
    assert set(rows[2]["recognition"]) == {"context"}
    assert set(rows[3]["recognition"]) == {"context", "psl-context"}
    for depth in (2, 3):
        assert all(0 <= v < 1 for v in rows[depth]["recognition"].values())
    # the PSL context layer learned the order of the skills
    assert [["Load"], "Corridor"] in rows[3]["context_hypotheses"]
    records = read_trials(tmp_path / "trials.jsonl")
    by_depth = {d: [r for r in records if r["case"] == f"depth {d}"] for d in (1, 2, 3)}
    assert [r["start"] for r in by_depth[1]] == [r["start"] for r in by_depth[3]]
    assert set(by_depth[2][0]["contexts"]) == {"context"}
    assert set(by_depth[3][0]["contexts"]) == {"context", "psl-context"}
    assert "| 3     | observation + Bayesian context + PSL context" in (tmp_path / "table.md").read_text()


def test_routine_quick(tmp_path):
    from hpsl.experiments.routine import behaviors_in_order, routine_steps

    result = run_experiment("routine", quick=True, workers=2, out=tmp_path, echo=lambda _: None)
    rows = {r["case"]: r for r in result["rows"]}
    assert list(rows) == ["depth 2, Breakfast", "depth 2, News", "depth 3, Breakfast", "depth 3, News"]
    assert routine_steps("Breakfast") == ["Wake", "ToKitchen", "Serve", "ToTV"]
    assert routine_steps("News") == ["Wake", "ToTV"]
    records = read_trials(tmp_path / "trials.jsonl")
    assert records == result["records"] and len(records) == 4
    assert {r["case"]: r["depth"] for r in records} == {c: int(c[6]) for c in rows}
    # every row drives from the same start with the same seed
    assert len({tuple(r["start"]) for r in records}) == 1 and len({r["seed"] for r in records}) == 1
    depth3 = [r for r in records if r["depth"] == 3]
    assert all(set(r["contexts"]) == {"context", "order"} for r in depth3)
    # the order layer is clamped: its routine holds the whole run
    assert [r["contexts"]["order"][0][0] for r in depth3] == ["Breakfast", "News"]
    # the depth-2 stack is one file for both routines, the depth-3 one is clamped per routine
    assert {r["stack"] for r in records} == {"depth2.npz", "depth3-breakfast.npz", "depth3-news.npz"}
    from hpsl.experiments.routine import MEASURES

    for r in records:
        assert all(b in ("Wake", "ToKitchen", "Serve", "ToTV") for b in behaviors_in_order(r))
        routine = r["case"].split(", ")[1]
        assert MEASURES["behaviors in order"](r) == (behaviors_in_order(r) == routine_steps(routine))
    assert [r["in_order"] for r in result["rows"]] == [
        sum(MEASURES["behaviors in order"](r) for r in records if r["case"] == c) for c in rows]
    assert "| depth 3, News " in (tmp_path / "table.md").read_text()
