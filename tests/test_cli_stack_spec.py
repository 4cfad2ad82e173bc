"""``hpsl apartment --stack SPEC.json``: the stack comes from a spec file; its errors are one line."""

from __future__ import annotations

import json

import pytest

from hpsl import cli
from hpsl.layers import PSLContextLayer

FAST = ["apartment", "--quick", "--demos", "1", "--ticks", "40", "--starts", "4", "--no-rerun", "--workers", "1"]


def test_the_job_trains_and_saves_the_stack_of_the_spec(tmp_path, capsys):
    from hpsl.stack import Stack

    spec = tmp_path / "spec.json"
    spec.write_text(json.dumps({"layers": ["observation", "bayesian-context", {"type": "psl-context", "period": 10}],
                                "modules": "default", "seed": 3}))
    assert cli.main([*FAST, "--stack", str(spec), "--out", str(tmp_path / "out")]) == 0
    assert "training the given 3-layer stack" in capsys.readouterr().out
    saved = Stack.load(tmp_path / "out" / "stack.npz")
    assert [type(n).__name__ for n in saved.layers] == ["ObservationLayer", "BayesianContextLayer", "PSLContextLayer"]
    assert isinstance(saved.layers[2], PSLContextLayer) and saved.layers[2].period == 10


@pytest.mark.parametrize("content, message", [
    ("{\"layers\": [", "not valid JSON (Expecting value at line 1, column 13)"),
    (json.dumps({"layers": ["observation", "no-such-layer"]}), "no layer named 'no-such-layer'"),
    (json.dumps({"layer": []}), "a stack spec is a mapping with a 'layers' list"),
    (json.dumps({"layers": [{"type": "psl-context", "nonsense": 1}]}), "nonsense"),
    (json.dumps({"layers": [{"type": "observation", "params": {"eps": "x"}}]}), "params"),
])
def test_a_bad_spec_is_one_error_line_before_any_work(tmp_path, capsys, content, message):
    spec = tmp_path / "spec.json"
    spec.write_text(content)
    out = tmp_path / "out"
    assert cli.main([*FAST, "--stack", str(spec), "--out", str(out)]) == 2
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"hpsl: error: --stack {spec}: ") and message in err[0], err
    assert not out.exists() and captured.out == ""  # nothing done


def test_a_missing_spec_file_is_one_error_line(tmp_path, capsys):
    assert cli.main([*FAST, "--stack", str(tmp_path / "nope.json"), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nope.json: cannot read it" in err[0]


@pytest.mark.parametrize("options, named", [
    (["--preset", "paper"], "--preset paper"),
    (["--timing", "fixed"], "--timing fixed"),
    (["--preset", "controller", "--timing", "change"], "--preset controller and --timing change"),  # defaults too
])
def test_preset_or_timing_with_a_spec_is_one_error_line_before_any_work(tmp_path, capsys, monkeypatch,
                                                                        options, named):
    import hpsl.experiments.apartment as apartment

    called = []
    monkeypatch.setattr(apartment, "apartment_job", lambda **kw: called.append(kw))
    spec = tmp_path / "spec.json"
    spec.write_text(json.dumps({"layers": ["observation", "bayesian-context"], "modules": "default"}))
    out = tmp_path / "out"
    assert cli.main([*FAST, "--stack", str(spec), *options, "--out", str(out)]) == 2
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"hpsl: error: {named} cannot be used with --stack {spec}: "), err
    assert '"params"' in err[0] and "examples/apartment_stack.json" in err[0]
    assert not out.exists() and captured.out == "" and called == []


def test_preset_and_timing_reach_the_built_in_stack(tmp_path, monkeypatch):
    import hpsl.experiments.apartment as apartment

    called = []
    monkeypatch.setattr(apartment, "apartment_job", lambda **kw: called.append(kw))
    assert cli.main([*FAST, "--preset", "paper", "--timing", "fixed", "--out", str(tmp_path)]) == 0
    assert cli.main([*FAST, "--out", str(tmp_path)]) == 0
    assert [(c["preset"], c["timing"], c["stack"]) for c in called] == [("paper", "fixed", None),
                                                                        ("controller", "change", None)]


def test_the_help_says_the_defaults_and_what_stack_refuses(capsys):
    with pytest.raises(SystemExit):
        cli.main(["apartment", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "refused with --stack (default: controller)" in text and "refused with --stack (default: change)" in text
    assert "--preset and --timing are refused with it" in text


def test_the_example_spec_is_the_built_in_stack(tmp_path):
    """examples/apartment_stack.json, the file the error points to, describes apartment_stack() exactly."""
    from pathlib import Path

    from hpsl.experiments import apartment_stack
    from hpsl.psl._io import load_arrays
    from hpsl.stack import _STACK_KIND, _STACK_VERSION, Stack

    spec = json.loads((Path(__file__).resolve().parents[1] / "examples" / "apartment_stack.json").read_text())
    Stack.from_spec(spec).save(tmp_path / "from-spec.npz")
    apartment_stack().save(tmp_path / "built-in.npz")
    a, _ = load_arrays(tmp_path / "from-spec.npz", _STACK_KIND, (_STACK_VERSION,))
    b, _ = load_arrays(tmp_path / "built-in.npz", _STACK_KIND, (_STACK_VERSION,))
    assert a == b and a["stack"]["layers"][0]["params"]["timing"] == "change"
