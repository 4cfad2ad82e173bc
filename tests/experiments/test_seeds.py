"""Tuning and report seeds, Wilson and t intervals, and tables pooled over seeds."""

import json
import math

import pytest

from hpsl.experiments.seeds import (REPORT_SEEDS, TUNING_SEEDS, parse_seeds, pooled_counts, pooled_table,
                                    run_seeds, seed_role, t_interval, wilson)


def test_tuning_and_report_seeds_are_disjoint_and_named():
    assert not set(TUNING_SEEDS) & set(REPORT_SEEDS) and len(REPORT_SEEDS) >= 3
    assert {0, 5, 7} <= set(TUNING_SEEDS)
    assert [seed_role(s) for s in (0, REPORT_SEEDS[0], 123456)] == ["tuning", "report", "other"]


def test_wilson_interval_against_its_formula():
    # 18 of 20: the textbook Wilson interval at 95 % is 0.699 to 0.972
    lo, hi = wilson(18, 20)
    assert lo == pytest.approx(0.6990, abs=5e-4) and hi == pytest.approx(0.9721, abs=5e-4)
    # all and nothing: one end at the bound, the other inside
    assert wilson(20, 20)[1] == 1.0 and 0.83 < wilson(20, 20)[0] < 0.84
    assert wilson(0, 20)[0] == 0.0 and 0.16 < wilson(0, 20)[1] < 0.17
    for bad in [(3, 2), (-1, 4), (1, 0)]:
        with pytest.raises(ValueError, match="0 <= k <= n"):
            wilson(*bad)


def test_t_interval_of_three_values():
    mean, lo, hi = t_interval([1.0, 2.0, 3.0])
    # sd 1, t(2) = 4.303: half width 4.303 / sqrt(3)
    assert mean == 2.0 and hi - mean == pytest.approx(4.303 / math.sqrt(3), rel=1e-9) and mean - lo == hi - mean
    assert t_interval([0.5]) == (0.5, 0.5, 0.5)
    with pytest.raises(ValueError):
        t_interval([])


def test_parse_seeds():
    assert parse_seeds(["report"]) == list(REPORT_SEEDS)
    assert parse_seeds(["3", "11"]) == [3, 11]
    for bad, match in [(["x"], "non-negative int"), (["-1"], "non-negative"), (["3", "3"], "twice"), ([], "at least")]:
        with pytest.raises(ValueError, match=match):
            parse_seeds(bad)


def test_pooled_counts_per_case_and_seed():
    records = {1: [{"case": "a", "ok": True}, {"case": "a", "ok": False}, {"case": "b", "ok": True}],
               2: [{"case": "a", "ok": True}, {"case": "a", "ok": True}, {"case": "b", "ok": False}]}
    rows = pooled_counts(records, {"ok": lambda r: r["ok"]})
    assert [(r["case"], r["per_seed"], r["k"], r["n"]) for r in rows] == [
        ("a", {1: (1, 2), 2: (2, 2)}, 3, 4), ("b", {1: (1, 1), 2: (0, 1)}, 1, 2)]
    assert (rows[0]["low"], rows[0]["high"]) == wilson(3, 4)
    table, notes = pooled_table(rows, [], [1, 2])
    assert "| a    | ok      | 1/2" in table and "3/4 (75%)" in table
    assert "seed 1 (tuning)" in table and "tuning seed" in notes[0]


def test_run_seeds_writes_each_seed_and_a_pooled_table(tmp_path):
    lines = []
    out = run_seeds("target-reaching", [3, 4], out=tmp_path, quick=True, workers=1, echo=lines.append)
    assert (tmp_path / "seed-3" / "trials.jsonl").exists() and (tmp_path / "seed-4" / "trials.jsonl").exists()
    pooled = json.loads((tmp_path / "pooled.json").read_text())
    assert pooled["roles"] == {"3": "tuning", "4": "tuning"}
    row = next(r for r in pooled["counts"] if r["case"] == "PSL" and r["measure"] == "reached TV")
    per_seed = out["per_seed"]
    for s in (3, 4):
        rs = [r for r in per_seed[s]["records"] if r["case"] == "PSL"]
        assert row["per_seed"][str(s)] == [sum(r["goal_reached"] for r in rs), len(rs)]
    table = (tmp_path / "table.md").read_text()
    assert "pooled over 2 seeds (quick check, not a result)" in table and "seed 3 (tuning)" in table
    # a different seed draws different starts: the two seeds are not one run twice
    assert per_seed[3]["records"][0]["start_pose"] != per_seed[4]["records"][0]["start_pose"]
