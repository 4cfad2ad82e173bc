"""The peers in the experiments (issue 8): S-Learning in `sine`, PPMd in `discrete-peers`,
GMR in `target-reaching`, and the one line each prints when its package is missing."""

from __future__ import annotations

import sys

import pytest

from hpsl.experiments import run_experiment


def test_sine_quick_has_the_s_learning_rows(tmp_path):
    lines: list[str] = []
    out = run_experiment("sine", quick=True, out=tmp_path, echo=lines.append)
    assert set(out["errors"]) == {"PSL", "Markov-1", "S-Learning", "S-Learning m=10"}
    # 50 s of sine (5 periods): PSL already makes fewer errors than S-Learning (that its library
    # is also smaller shows on the full 200 s only: tests/psl/test_slearning.py)
    assert out["errors"]["PSL"] < out["errors"]["S-Learning"]
    assert out["grown_last_quarter"]["S-Learning"] > 0 and out["library"]["S-Learning"] > 0
    table = (tmp_path / "table.md").read_text()
    row = next(line for line in table.splitlines() if line.startswith("| S-Learning "))
    assert f"| {out['errors']['S-Learning']} " in row and f"| {out['library']['S-Learning']} " in row
    assert "keeps growing" in row  # Paper IV's claim beside the numbers
    assert any("S-Learning m=10" in line for line in lines)


def test_discrete_peers_quick_has_the_ppmd_information_bar(tmp_path):
    pytest.importorskip("pyppmd", reason="the information bar needs pyppmd (pip install 'hpsl[peers]')")
    out = run_experiment("discrete-peers", quick=True, out=tmp_path, echo=lambda s: None)
    bar = {r["stream"]: r for r in out["information_bar"]}
    assert set(bar) == {"sine Case 3", "noisy cycles", "Khepera load-transport-unload"}
    for r in bar.values():
        assert 0 < r["ppmd_bits"] < r["log2_alphabet"]  # every stream is compressible
    # the noisy cycles' true entropy rate is a lower bound PPMd comes close to
    cycles = bar["noisy cycles"]
    assert cycles["entropy_rate"] < cycles["ppmd_bits"] < 1.5 * cycles["entropy_rate"]
    assert "Information bar: PPMd's bits per symbol" in (tmp_path / "table.md").read_text()


def test_a_missing_peer_package_is_one_line_not_a_failure(monkeypatch):
    from hpsl.experiments.discrete_peers import information_bar
    from hpsl.experiments.target_reaching import available_methods

    monkeypatch.setitem(sys.modules, "pyppmd", None)  # import pyppmd now raises ImportError
    monkeypatch.setitem(sys.modules, "gmr", None)
    lines: list[str] = []
    assert information_bar([("a stream", [0, 1] * 50), ("another", [1, 2] * 50)], lines.append) is None
    assert lines == ["PPMd information bar skipped: pyppmd is not installed (pip install 'hpsl[peers]' adds it)"]
    said: list[str] = []
    assert available_methods(said.append) == ("PSL", "PSL, no seeker", "PSL, condensed", "kNN cloning", "fallback alone")
    assert said == ["GMR left out: the gmr package is not installed (pip install 'hpsl[peers]' adds it)"]


def test_target_reaching_has_a_gmr_row_when_gmr_is_installed():
    pytest.importorskip("gmr", reason="the GMR row needs gmr (pip install 'hpsl[peers]')")
    from hpsl.experiments.target_reaching import METHODS, _stack
    from hpsl.modules import GMRInverse

    said: list[str] = []
    from hpsl.experiments.target_reaching import available_methods

    assert available_methods(said.append) == METHODS and "GMR" in METHODS and not said
    assert type(_stack("GMR", 0)["inverse"]) is GMRInverse
