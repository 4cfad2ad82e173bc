"""Keyboard teleoperation driven by scripted key presses; live streaming to an .rrd file."""

import argparse

import numpy as np
import pytest

from hpsl.demos import load_demonstrations
from hpsl.robots import KompaiLike
from hpsl.teleop import (Joypad, ScriptedKeys, configure_parser, run, teleoperate)
from hpsl.worlds import FakeWorld, room


def _args(tmp_path, *extra):
    parser = configure_parser(argparse.ArgumentParser(prog="hpsl teleop"))
    return parser.parse_args(["--out", str(tmp_path / "demos.npz"), *extra])


def test_joypad_steps_and_stops():
    pad = Joypad(KompaiLike())
    for key in "www":
        pad.press(key)
    assert pad.v == pytest.approx(0.3)
    for key in "a" * 20:
        pad.press(key)
    assert pad.omega == pytest.approx(1.2)  # saturates at the robot's limit
    pad.press(" ")
    assert pad.v == 0 and pad.omega == 0
    assert pad.press("q") is False


def test_scripted_keys_drive_the_robot_and_record_a_demonstration():
    env = FakeWorld(room(6.0, 4.0), robot=KompaiLike(range_noise=0.0), seed=0)
    # 4 presses of w (0.4 m/s) then 20 periods of holding: 1 s at 0.4 m/s, then stop
    script = ["w", "w", "w", "w"] + [""] * 20 + [" "] + [""] * 5
    demo = teleoperate(env, ScriptedKeys(script), label="forward", realtime=False,
                       start=(1.0, 2.0, 0.0))
    assert demo.label == "forward" and len(demo) == 1 + len(script)
    np.testing.assert_allclose(demo.actions[1:5, 0], [0.1, 0.2, 0.3, 0.4])
    assert np.all(demo.actions[5:25, 0] == 0.4) and np.all(demo.actions[25:, 0] == 0)
    assert env.pose[0] == pytest.approx(1.0 + 0.05 * (0.1 + 0.2 + 0.3 + 0.4 * 21), abs=1e-9)
    assert demo.step_labels == ("forward",) * len(demo)
    # where the robot was at every event, and when
    assert demo.poses.shape == (len(demo), 3) and np.array_equal(demo.poses[-1], env.pose)
    np.testing.assert_allclose(demo.poses[0], [1.0, 2.0, 0.0])
    np.testing.assert_allclose(demo.timestamps, np.arange(len(demo)) * env.dt, atol=1e-12)
    assert (demo.world, demo.start, demo.start_pose, demo.seed) == ("room", None, (1.0, 2.0, 0.0), None)


def test_q_ends_the_recording_early():
    env = FakeWorld(room(), seed=0)
    demo = teleoperate(env, ScriptedKeys("ww..q...."), realtime=False)
    assert len(demo) == 1 + 4


def test_run_records_to_a_file_and_appends(tmp_path, capsys):
    args = _args(tmp_path, "--world", "room", "--sim", "fake", "--label", "turn")
    assert run(args, keys=ScriptedKeys("aaa" + "." * 10)) == 0
    assert run(_args(tmp_path, "--world", "room", "--sim", "fake", "--keys", "ww...")) == 0
    demos = load_demonstrations(tmp_path / "demos.npz")
    assert [d.label for d in demos] == ["turn", "teleop"]
    assert [(d.world, d.start, d.seed) for d in demos] == [("room", "middle", 0)] * 2  # the room's first start
    assert demos[0].poses.shape == (14, 3) and demos[0].start_pose == tuple(demos[0].poses[0])
    assert len(demos[0]) == 14 and demos[0].actions[-1, 1] == pytest.approx(3 * 1.2 / 8)
    assert "holds 2 demonstration(s)" in capsys.readouterr().out


def test_run_reports_a_bad_world(tmp_path, capsys):
    assert run(_args(tmp_path, "--world", "moon", "--sim", "fake", "--keys", "q")) == 2
    assert capsys.readouterr().err.startswith("hpsl: error: unknown world 'moon'")


def test_run_on_dart_with_khepera_in_the_corridor(tmp_path):
    pytest.importorskip("dartpy")
    args = _args(tmp_path, "--world", "corridor", "--keys", "ww" + "." * 20)
    assert run(args) == 0
    (demo,) = load_demonstrations(tmp_path / "demos.npz")
    assert demo.layout.names[:2] == ("left", "right") and demo.rate == 10.0
    assert demo.actions[-1].tolist() == pytest.approx([0.02, 0.02])


def test_streaming_to_rerun_writes_a_readable_recording(tmp_path):
    pytest.importorskip("rerun")
    from rerun.chunk import RrdReader

    rrd = tmp_path / "run.rrd"
    args = _args(tmp_path, "--world", "room", "--sim", "fake", "--rerun", str(rrd),
                 "--keys", "wwa" + "." * 7)
    assert run(args) == 0
    store = RrdReader(rrd).stream().collect()
    paths = set(store.schema().entity_paths())
    assert {"/world/boxes", "/world/regions", "/robot/body", "/robot/rays", "/command/v",
            "/sensors/laser_0"} <= paths
    summary = store.summary()
    body = next(line for line in summary.splitlines() if line.startswith("/robot/body "))
    assert "rows=11" in body  # the first event and ten control periods


def test_terminal_keys_read_raw_presses_from_a_pty_and_restore_it():
    pty = pytest.importorskip("pty")
    import os
    import termios

    from hpsl.teleop import TerminalKeys

    master, slave = pty.openpty()
    with open(slave, "r", closefd=True) as tty_in:
        before = termios.tcgetattr(slave)
        with TerminalKeys(tty_in) as keys:
            assert not termios.tcgetattr(slave)[3] & termios.ICANON  # no Enter needed
            os.write(master, b"wa q")
            assert keys.keys(0.2) == ["w", "a", " ", "q"]  # stops at q
            assert keys.keys(0.01) == []
        assert termios.tcgetattr(slave) == before
    os.close(master)


def test_terminal_keys_refuse_a_non_terminal(tmp_path):
    from hpsl.teleop import TerminalKeys

    with open(tmp_path / "f", "w+") as f, pytest.raises(RuntimeError, match="needs a terminal"):
        with TerminalKeys(f):
            pass


class _KeysThen(ScriptedKeys):
    """Scripted keys that run ``action`` when the person has finished driving."""

    def __init__(self, script, action):
        super().__init__(script)
        self._action = action

    def keys(self, timeout):
        pressed = super().keys(timeout)
        if pressed == ["q"]:
            self._action()
        return pressed


def test_unreadable_out_file_is_reported_before_driving(tmp_path, capsys):
    bad = tmp_path / "demos.npz"
    bad.write_text("garbage")
    driven = []
    keys = _KeysThen("www", lambda: driven.append(True))
    assert run(_args(tmp_path, "--world", "room", "--sim", "fake"), keys=keys) == 2
    err = capsys.readouterr().err
    assert "--out" in err and "cannot be appended to" in err and "Nothing was recorded" in err
    assert driven == [] and bad.read_text() == "garbage"  # not driven, file left alone


def test_unusable_rerun_target_is_reported_before_driving(tmp_path, capsys):
    pytest.importorskip("rerun")
    target = tmp_path / "no" / "such" / "dir" / "r.rrd"
    args = _args(tmp_path, "--world", "room", "--sim", "fake", "--rerun", str(target),
                 "--keys", "www")
    assert run(args) == 2
    assert "cannot stream to rerun target" in capsys.readouterr().err
    assert not (tmp_path / "demos.npz").exists()


def test_a_failed_save_keeps_the_recording_in_a_sibling_file(tmp_path, capsys):
    out = tmp_path / "demos.npz"
    keys = _KeysThen("ww...", lambda: out.mkdir())  # --out turns into a folder meanwhile
    assert run(_args(tmp_path, "--world", "room", "--sim", "fake"), keys=keys) == 1
    (rescued,) = tmp_path.glob("demos-unsaved-*.npz")
    assert str(rescued) in capsys.readouterr().err
    (demo,) = load_demonstrations(rescued)
    assert len(demo) == 6 and demo.actions[1, 0] > 0


@pytest.mark.parametrize("label", ["", "tab\there"])
def test_a_bad_label_is_refused_before_driving(tmp_path, capsys, label):
    driven = []
    keys = _KeysThen("www", lambda: driven.append(True))
    assert run(_args(tmp_path, "--world", "room", "--sim", "fake", "--label", label), keys=keys) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"hpsl: error: --label {label!r}: ") and "Nothing was recorded" in err
    assert err.count("\n") == 1 and driven == [] and not (tmp_path / "demos.npz").exists()


def test_spawn_without_a_display_is_refused_before_driving(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    driven = []
    keys = _KeysThen("www", lambda: driven.append(True))
    args = _args(tmp_path, "--world", "room", "--sim", "fake", "--rerun", "spawn")
    assert run(args, keys=keys) == 2
    err = capsys.readouterr().err
    assert "--rerun spawn needs a display" in err and "rerun --web-viewer drive.rrd" in err
    assert driven == []


class _StuckStream:
    """A rerun stream whose viewer never answers: close() reports a problem (after its timeout)."""

    def __init__(self, out):
        self.out = out
        self.logged = 0
        self.saved_when_closed = None

    def log(self, step, event):
        self.logged += 1

    def close(self, timeout=5.0):
        self.saved_when_closed = self.out.is_file()
        return "Flush timed out - not all log messages were sent"


def test_the_drive_is_saved_before_the_stream_is_closed(tmp_path, capsys, monkeypatch):
    import hpsl.teleop as teleop

    out = tmp_path / "demos.npz"
    stream = _StuckStream(out)
    monkeypatch.setattr(teleop, "_check_display", lambda target: None)
    monkeypatch.setattr(teleop, "_open_stream", lambda target, env: stream)
    args = _args(tmp_path, "--world", "room", "--sim", "fake", "--rerun", "spawn", "--keys", "ww...")
    assert run(args) == 0
    assert stream.saved_when_closed is True and stream.logged == 6
    (demo,) = load_demonstrations(out)
    assert len(demo) == 6
    captured = capsys.readouterr()
    assert "the rerun stream to 'spawn' could not be finished (Flush timed out" in captured.err
    assert "the demonstration is saved" in captured.err and "now holds 1 demonstration(s)" in captured.out


class _CtrlCAfter(ScriptedKeys):
    def __init__(self, script, periods):
        super().__init__(script)
        self.periods = periods

    def keys(self, timeout):
        if self.periods == 0:
            raise KeyboardInterrupt
        self.periods -= 1
        return super().keys(timeout)


def test_ctrl_c_ends_the_drive_and_keeps_it(tmp_path, capsys):
    assert run(_args(tmp_path, "--world", "room", "--sim", "fake"), keys=_CtrlCAfter("w" * 20, 3)) == 0
    (demo,) = load_demonstrations(tmp_path / "demos.npz")
    assert len(demo) == 4 and demo.actions[-1, 0] > demo.actions[1, 0] > 0


def test_teleop_options_are_checked(tmp_path, capsys):
    for bad in (["--seconds", "0"], ["--seconds", "inf"], ["--seed", "-2"]):
        with pytest.raises(SystemExit):
            _args(tmp_path, *bad)
