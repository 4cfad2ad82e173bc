"""Run folders: what is written, how, and what happens without matplotlib."""

import json
import sys

import numpy as np

from hpsl.experiments.report import RunFolder, markdown_table, plots_available, read_trials


def test_run_folder_files(tmp_path):
    lines = []
    folder = RunFolder(tmp_path / "run", "demo", echo=lines.append)
    folder.write_config({"seed": 3, "starts": [(1.0, 2.0, np.float64(0.5))], "n": np.int64(4)})
    config = json.loads((tmp_path / "run" / "config.json").read_text())
    assert config["experiment"] == "demo"
    assert config["parameters"] == {"seed": 3, "starts": [[1.0, 2.0, 0.5]], "n": 4}
    assert set(config["versions"]) >= {"python", "numpy", "hpsl", "dartpy", "matplotlib", "ray"}
    records = [{"case": "1", "path": [[0.0, 1.0, 2.0]]}, {"case": "2", "path": []}]
    folder.write_trials(records)
    text = (tmp_path / "run" / "trials.jsonl").read_text()
    assert text == '{"case":"1","path":[[0.0,1.0,2.0]]}\n{"case":"2","path":[]}\n'
    assert read_trials(tmp_path / "run" / "trials.jsonl") == records
    folder.write_table("A title", markdown_table(["a", "bb"], [[1, "x"], [22, "yyy"]]), ["a note"])
    table = (tmp_path / "run" / "table.md").read_text()
    assert table == "# A title\n\n| a  | bb  |\n|----|-----|\n| 1  | x   |\n| 22 | yyy |\n\n- a note\n"
    assert lines == [table.rstrip("\n")]
    folder.phase("trials", 1.23456)
    folder.finish(workers=2, engine="process")
    run = json.loads((tmp_path / "run" / "run.json").read_text())
    assert run == {"experiment": "demo", "phases": {"trials": 1.235}, "workers": 2, "engine": "process"}
    assert not [p for p in (tmp_path / "run").iterdir() if p.name.endswith(".tmp")]


def test_figures_are_skipped_with_one_line_naming_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    lines = []
    assert plots_available(lines.append) is False
    assert lines == ["figures skipped: matplotlib is not installed (pip install 'hpsl[plots]')"]


def test_a_file_where_the_folder_should_be_is_an_error(tmp_path):
    import pytest

    (tmp_path / "f").write_text("x")
    with pytest.raises(NotADirectoryError, match="not a folder"):
        RunFolder(tmp_path / "f", "demo")
