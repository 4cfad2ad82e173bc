"""What a new user meets first: --version, python -m hpsl, --help, errors, Ctrl-C, pipes, --quick."""

from __future__ import annotations

import errno
import io
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hpsl import cli
from hpsl.cli import main

ROOT = Path(__file__).resolve().parents[1]


def _env() -> dict[str, str]:
    return dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))


def test_version_and_python_dash_m():
    import hpsl

    out = subprocess.run([sys.executable, "-m", "hpsl", "--version"], capture_output=True, text=True,
                         env=_env(), timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith(f"hpsl {hpsl.__version__} (")


def test_help_says_what_bare_hpsl_runs_with_every_default(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    text = " ".join(capsys.readouterr().out.split())  # argparse wraps lines
    assert "Bare `hpsl` runs the apartment job (`hpsl apartment`)" in text
    assert "options of the apartment job (also after bare `hpsl`):" in text
    assert "--starts AREA [AREA ...]" in text and "(default: 4 6 10 7)" in text
    assert "2 (kitchen), 3 (bed), 4 (living room start)" in text and "10 (test case 10 start)" in text
    for shown in ("(default: dart)", "(default: 10)", "(default: 900)", "(default: controller)",
                  "(default: change)", "(default: hpsl-out)", "(default: 0)"):
        assert shown in text, shown
    with pytest.raises(SystemExit):
        main(["sine", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "seconds of sine (default: 200.0)" in text and "(default: 0.05)" in text


@pytest.mark.parametrize("argv, said", [
    (["recognize", "--nu", "0"], "argument --nu: expected a positive whole number, got '0'"),
    (["recognize", "--tests", "-1"], "argument --tests: expected a positive whole number"),
    (["sine", "--duration", "nan"], "argument --duration: expected a positive number, got 'nan'"),
    (["sine", "--sigma2", "0"], "argument --sigma2: expected a positive number"),
    (["--ticks", "0"], "argument --ticks: expected a positive whole number"),
    (["--seed", "-1"], "argument --seed: expected a non-negative whole number"),
])
def test_options_are_checked_before_any_work(argv, said, capsys):
    t0 = time.perf_counter()
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("hpsl: error: ") and said in err and err.count("\n") == 1, err
    assert time.perf_counter() - t0 < 5  # no teacher, no training ran before the error


def test_output_paths_that_cannot_be_written_are_one_line(tmp_path, capsys):
    a_file = tmp_path / "a-file"
    a_file.write_text("mine")
    cases = [
        (["--out", str(a_file)], f"hpsl: error: --out {a_file} is a file, not a folder"),
        (["--out", str(a_file / "sub")], f"hpsl: error: --out {a_file / 'sub'}: cannot make this folder"),
        (["sine", "--rrd", str(a_file / "x.rrd")], "hpsl: error: --rrd"),
        (["sine", "--rrd", str(tmp_path)], f"hpsl: error: --rrd {tmp_path} is a folder, not a file"),
        (["experiment", "sine", "--out", str(a_file)], "is a file, not a folder"),
    ]
    for argv, said in cases:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert said in err and err.count("\n") == 1 and "Traceback" not in err, err
    assert a_file.read_text() == "mine"


def test_rrd_in_a_missing_folder_is_made(tmp_path, capsys):
    pytest.importorskip("rerun")
    target = tmp_path / "nodir" / "x.rrd"
    assert main(["sine", "--duration", "20", "--rrd", str(target)]) == 0
    assert target.is_file() and target.stat().st_size > 0


def test_a_read_only_folder_is_found_before_work(tmp_path, monkeypatch, capsys):
    real = cli.tempfile.NamedTemporaryFile

    def read_only(*args, **kwargs):
        if Path(kwargs["dir"]) == tmp_path / "ro":
            raise PermissionError(errno.EACCES, "Permission denied")
        return real(*args, **kwargs)

    monkeypatch.setattr(cli.tempfile, "NamedTemporaryFile", read_only)
    (tmp_path / "ro").mkdir()
    assert main(["--out", str(tmp_path / "ro")]) == 2
    assert capsys.readouterr().err == f"hpsl: error: --out {tmp_path / 'ro'}: cannot write there (Permission denied)\n"


def test_demonstrations_survive_a_disk_that_fills_after_the_teacher(tmp_path, monkeypatch, capsys):
    import hpsl.demos as demos
    import tempfile

    out, spare = tmp_path / "out", tmp_path / "spare"
    spare.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(spare))
    real = demos.save_demonstrations

    def full_disk(path, items):
        if Path(path).parent == out:
            raise OSError(errno.ENOSPC, "No space left on device", str(path))
        return real(path, items)

    monkeypatch.setattr(demos, "save_demonstrations", full_disk)
    assert main(["--quick", "--demos", "1", "--ticks", "5", "--starts", "4", "--no-rerun", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    (rescued,) = spare.glob("demonstrations-unsaved-*.npz")
    assert err == (f"hpsl: error: could not save the 4 demonstrations to {out / 'demonstrations.npz'} "
                   f"(No space left on device); they were saved to {rescued} instead\n")
    assert [d.label for d in demos.load_demonstrations(rescued)] == ["ToTV", "Wake", "ToKitchen", "Serve"]


class _Recorder(io.StringIO):
    """A stdout that notes, for every write, whether a flush followed before the next write."""

    def __init__(self):
        super().__init__()
        self.unflushed = 0
        self.lines_flushed = []

    def write(self, text):
        self.unflushed += 1
        return super().write(text)

    def flush(self):
        if self.unflushed:
            self.lines_flushed.append(self.getvalue().count("\n"))
        self.unflushed = 0

    def isatty(self):
        return False


def test_every_line_is_flushed_so_a_pipe_sees_it_at_once(monkeypatch):
    out = _Recorder()
    monkeypatch.setattr(sys, "stdout", out)
    assert main(["sine", "--duration", "20"]) == 0
    n = out.getvalue().count("\n")
    assert n > 10 and out.lines_flushed == list(range(1, n + 1))  # a flush after each line


def test_quiet_prints_nothing_and_verbose_goes_before_or_after_the_command(capsys):
    assert main(["-q", "sine", "--duration", "20"]) == 0
    assert capsys.readouterr().out == ""
    assert main(["sine", "--quiet", "--duration", "20"]) == 0
    assert capsys.readouterr().out == ""
    assert main(["sine", "-v", "--duration", "20"]) == 0
    assert "recognition error" in capsys.readouterr().out


def test_a_broken_pipe_ends_quietly():
    cmd = [sys.executable, "-m", "hpsl", "sine", "--duration", "20"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=_env())
    first = proc.stdout.readline()
    proc.stdout.close()  # the reader goes away, as `hpsl | head -1` does
    _, err = proc.communicate(timeout=60)
    assert first.startswith(b"Case 3 (Paper IV)")
    assert proc.returncode in (0, 141) and b"Traceback" not in err, err


def test_ctrl_c_is_one_line_and_exit_130(tmp_path):
    proc = subprocess.Popen([sys.executable, "-m", "hpsl", "--quick", "--out", str(tmp_path)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=_env())
    assert proc.stdout.readline().startswith(b"hpsl apartment job:")  # the job is under way
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and err == b"hpsl: interrupted\n", err


def test_an_error_raised_because_of_ctrl_c_still_reads_as_interrupted(monkeypatch, capsys):
    # Ctrl-C inside compiled code (dartpy) can come back as another exception
    def job(args, echo):
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(1)
        except BaseException:
            raise TypeError("a misleading error from a binding")
        return 0

    parser = cli._parser

    def patched():
        ap = parser()
        ap._subparsers._group_actions[0].choices["sine"].set_defaults(func=job)
        return ap

    monkeypatch.setattr(cli, "_parser", patched)
    assert main(["sine"]) == 130
    assert capsys.readouterr().err == "hpsl: interrupted\n"


def test_quick_first_run_reports_goals_and_replaces_old_recordings(tmp_path, capsys):
    pytest.importorskip("rerun")
    from hpsl.viz.rrd import read_recording

    stale = tmp_path / "run-from-99.rrd"
    stale.write_bytes(b"an earlier run")
    assert main(["--quick", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "4 behaviors x 3 demonstrations (fake world)" in out
    assert "removed 1 recording(s) of an earlier run" in out and not stale.exists()
    # measured (seed 0): both runs reach the goal of the behavior they show and stop there
    assert "mostly 'ToTV'; goal 1 (TV) reached at" in out
    assert "mostly 'ToKitchen'; goal 2 (kitchen) reached at" in out
    assert out.count(", stopped there;") == 2
    assert "(coverage: the share of ticks on which the observation layer had a trusted prediction" in out
    assert f"rerun --web-viewer {tmp_path}/run-from-4.rrd" in out
    assert sorted(p.name for p in tmp_path.glob("*.rrd")) == ["run-from-4.rrd", "run-from-7.rrd"]
    assert len(read_recording(tmp_path / "run-from-7.rrd").scalars("prediction/trust")[0]) == 600


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_a_status_line_on_a_terminal_only_and_wiped_before_each_line(monkeypatch):
    monkeypatch.setattr(cli._StatusLine, "after", 0.05)
    monkeypatch.setattr(cli._StatusLine, "every", 0.02)
    terminal, pipe = _Terminal(), io.StringIO()
    monkeypatch.setattr(sys, "stderr", terminal)
    monkeypatch.setattr(sys, "stdout", pipe)
    output = cli._Output(0)
    time.sleep(0.3)
    output.echo("a line")
    output.close()
    shown = terminal.getvalue()
    assert "\r\033[K  ... 0 s (Ctrl-C stops)" in shown and shown.endswith("\r\033[K")
    assert pipe.getvalue() == "a line\n"  # the output itself holds no status text
    quiet = _Terminal()
    monkeypatch.setattr(sys, "stderr", quiet)
    output = cli._Output(-1)  # -q: no status line either
    time.sleep(0.15)
    output.close()
    monkeypatch.setattr(sys, "stderr", io.StringIO())  # not a terminal: nothing
    output = cli._Output(0)
    assert output.status is None
    output.close()
    assert quiet.getvalue() == ""
