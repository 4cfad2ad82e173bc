"""The examples run as a user runs them, in seconds, and write readable recordings."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("rerun")

from hpsl.viz.rrd import read_recording  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


def run_example(name: str, cwd: Path) -> str:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    out = subprocess.run([sys.executable, str(ROOT / "examples" / name)], cwd=cwd, env=env,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return out.stdout


def test_two_layer(tmp_path):
    text = run_example("two_layer.py", tmp_path)
    assert "dispatch order: robot -> observation -> context -> inverse -> seek -> fallback -> arbiter -> forward" in text
    assert "0 bumps" in text and "'wander' dominant on 100% of ticks" in text
    rec = read_recording(tmp_path / "run.rrd")
    assert len(rec.points("world/robot")) == 400


def test_swap_layer(tmp_path):
    text = run_example("swap_layer.py", tmp_path)
    assert re.search(r"bayesian\s+: 'circle' dominant on 100% of ticks", text)
    assert re.search(r"psl-context\s+: 'circle' dominant on 100% of ticks", text)
    assert "responsibility/psl-context/circle" in " ".join(read_recording(tmp_path / "run_swapped.rrd").entities)


def test_three_layer(tmp_path):
    text = run_example("three_layer.py", tmp_path)
    two, three = (int(m) for m in re.findall(r"'circle' recognised (\d+) ticks after the switch", text))
    assert three < two  # the responsibility predictor on top speeds up the switch (28 against 45 measured)
    assert (tmp_path / "stack.dot").read_text().startswith("digraph hpsl {")
    assert "/responsibility/psl-context/circle" in read_recording(tmp_path / "switch.rrd").entities
