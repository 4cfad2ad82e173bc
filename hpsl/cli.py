"""The ``hpsl`` command.

``hpsl`` alone runs the default job, ``hpsl apartment``: the scripted teacher
demonstrates four behaviors in the DART apartment, a two-layer stack learns them,
recognizes held-out demonstrations and drives the robot (see :mod:`hpsl.jobs`);
``hpsl --quick`` is its short first run in the fake world.
``hpsl experiment NAME`` runs one of the dissertation's experiments into a run folder
(:mod:`hpsl.experiments`; ``hpsl experiment --list`` names them); ``hpsl sine`` and
``hpsl recognize`` are the ``sine`` and ``recognition`` experiments' jobs with their own
options; ``hpsl teleop`` records a demonstration by hand and ``hpsl view`` opens saved
demonstrations in rerun (:mod:`hpsl.viz.view`).

Conventions: output goes through :mod:`logging` (logger ``hpsl``) to stdout a line at a
time, so a pipe sees it as it comes (``-q``: errors only, ``-v``: debug lines too);
on a terminal a status line on stderr says how long the current phase has run. Every
option is checked, and every output path made and tried, before any work; bad input
and OS errors end in one ``hpsl: error:`` line and exit status 2; Ctrl-C in one line and
exit status 130.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import signal
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any, Callable, TextIO

from hpsl.errors import HpslError

log = logging.getLogger("hpsl")

# subcommand -> module with configure_parser(parser) and run(args) -> int
_PLUGINS = {
    "teleop": ("hpsl.teleop", "drive a robot from the keyboard and record a demonstration"),
    "view": ("hpsl.viz.view", "open saved demonstrations in rerun (a viewer or an .rrd file)"),
}
_COMMANDS = ("apartment", "recognize", "sine", "experiment", *_PLUGINS)
_VERBOSITY = ("-v", "--verbose", "-q", "--quiet")

#: ``hpsl --quick``: the apartment job's first run, seconds on a laptop (the fake world,
#: three demonstrations per behavior, two starts, in this process: starting worker processes
#: costs more than it saves here); any option given explicitly wins.
QUICK = {"sim": "fake", "demos": 3, "ticks": 600, "starts": ["4", "7"], "workers": 1}
DEFAULTS = {"sim": "dart", "demos": 10, "ticks": 900, "starts": ["4", "6", "10", "7"], "workers": None}
#: Options that choose the built-in stack (their defaults); ``--stack SPEC.json`` refuses them
#: (one ``hpsl: error:`` line before any work), since a spec describes its own stack.
STACK_OPTIONS = {"preset": "controller", "timing": "change"}


class CommandError(HpslError):
    """A command line that cannot run (an output path that cannot be written, ...)."""


# ------------------------------------------------------------------------- output
class _StatusLine:
    """On a terminal, one line on stderr saying how long the current phase has run.

    A phase is the time since the last output line. The line is redrawn twice a second
    from a daemon thread and wiped before every output line, so it never mixes with
    the output; off a terminal (a pipe, a file, CI) it does nothing.
    """

    #: seconds of silence before the line appears, and between redraws
    after = 2.0
    every = 0.5

    def __init__(self, stream: TextIO) -> None:
        self.stream = stream
        self.lock = threading.Lock()
        self._t0 = time.monotonic()
        self._shown = False
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="hpsl-status", daemon=True)
        self._thread.start()

    def _loop(self) -> None:
        while not self._stop.wait(self.every):
            seconds = time.monotonic() - self._t0
            if seconds >= self.after:
                with self.lock:
                    self.stream.write(f"\r\033[K  ... {seconds:.0f} s (Ctrl-C stops)")
                    self.stream.flush()
                    self._shown = True

    def wipe(self) -> None:
        """Clear the line (call with :attr:`lock` held) and start a new phase."""
        if self._shown:
            self.stream.write("\r\033[K")
            self.stream.flush()
            self._shown = False
        self._t0 = time.monotonic()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=1.0)
        with self.lock:
            self.wipe()


class _LineHandler(logging.Handler):
    """Writes each record as one line to ``stream`` and flushes it (also into a pipe)."""

    def __init__(self, stream: TextIO, status: _StatusLine | None) -> None:
        super().__init__()
        self.stream = stream
        self.status = status

    def emit(self, record: logging.LogRecord) -> None:
        try:
            text = self.format(record)
            if self.status is None:
                self.stream.write(text + "\n")
                self.stream.flush()
                return
            with self.status.lock:
                self.status.wipe()
                self.stream.write(text + "\n")
                self.stream.flush()
        except BrokenPipeError:  # the reader went away (``hpsl | head``): stop, see main()
            raise
        except Exception:  # logging's contract: a failing handler does not stop the program
            self.handleError(record)


class _Output:
    """The command's output for one call of :func:`main`: a handler on the ``hpsl`` logger."""

    def __init__(self, verbosity: int) -> None:
        stderr = sys.stderr
        status = _StatusLine(stderr) if verbosity >= 0 and _isatty(stderr) else None
        self.status = status
        self.handler = _LineHandler(sys.stdout, status)
        self.handler.setFormatter(logging.Formatter("%(message)s"))
        self._level = log.level
        self._propagate = log.propagate
        log.addHandler(self.handler)
        log.setLevel(logging.WARNING if verbosity < 0 else logging.DEBUG if verbosity > 0 else logging.INFO)
        log.propagate = False

    def echo(self, text: str) -> None:
        for line in str(text).split("\n"):
            log.info(line)

    def close(self) -> None:
        if self.handler is None:
            return
        if self.status is not None:
            self.status.close()
        log.removeHandler(self.handler)
        self.handler = None
        log.setLevel(self._level)
        log.propagate = self._propagate


def _isatty(stream: Any) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


# ------------------------------------------------------------------------- commands
Echo = Callable[[str], None]


def _sine(args: argparse.Namespace, echo: Echo) -> int:
    from hpsl.experiments.sine import sine_job

    if args.rrd is not None:
        _writable_file(args.rrd, "--rrd")
    sine_job(duration=args.duration, noise=args.noise, sigma2=args.sigma2, seed=args.seed, rrd=args.rrd,
             echo=echo)
    return 0


def _apartment(args: argparse.Namespace, echo: Echo) -> int:
    from hpsl.experiments.apartment import apartment_job

    chosen = QUICK if args.quick else DEFAULTS
    options = {k: chosen[k] if getattr(args, k) is None else getattr(args, k) for k in DEFAULTS}
    if args.stack is not None:
        given = [f"--{k} {getattr(args, k)}" for k in STACK_OPTIONS if getattr(args, k) is not None]
        if given:
            # these choose the built-in stack; a spec file describes its own, so they would be ignored
            raise CommandError(
                f"{' and '.join(given)} cannot be used with --stack {args.stack}: "
                f"{'they choose' if len(given) > 1 else 'it chooses'} the built-in stack's observation "
                "layer, and the spec describes its own (set its observation layer's "
                '"params" instead, e.g. "timing": "fixed"; examples/apartment_stack.json is the built-in '
                "stack as a spec)")
    stack = None if args.stack is None else _stack_from_file(args.stack)
    _writable_folder(args.out, "--out")
    apartment_job(sim=options["sim"], demos_per_behavior=options["demos"], ticks=options["ticks"],
                  starts=tuple(options["starts"]), out=args.out, seed=args.seed,
                  preset=args.preset or STACK_OPTIONS["preset"], timing=args.timing or STACK_OPTIONS["timing"],
                  rerun=not args.no_rerun, echo=echo, workers=options["workers"], stack=stack)


def _stack_from_file(path: str) -> Any:
    """``--stack SPEC.json``: the untrained stack :meth:`hpsl.Stack.from_spec` builds from the file."""
    import json

    from hpsl.stack import Stack

    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise CommandError(f"--stack {path}: cannot read it ({getattr(exc, 'strerror', None) or exc})") from exc
    try:
        spec = json.loads(text)
    except json.JSONDecodeError as exc:
        raise CommandError(f"--stack {path}: not valid JSON ({exc.msg} at line {exc.lineno}, "
                           f"column {exc.colno})") from exc
    try:
        return Stack.from_spec(spec)
    except (HpslError, ValueError, KeyError, TypeError) as exc:
        raise CommandError(f"--stack {path}: {_describe(exc)}") from exc


def _recognize(args: argparse.Namespace, echo: Echo) -> int:
    from hpsl.experiments.recognition import corridor_recognition_job

    corridor_recognition_job(demos_per_skill=args.demos, tests=args.tests, nu=args.nu, seed=args.seed,
                             echo=echo)
    return 0


def _experiment(args: argparse.Namespace, echo: Echo) -> int:
    from hpsl.experiments import EXPERIMENTS, default_out, experiment, run_experiment

    if args.list:
        width = max(map(len, EXPERIMENTS))
        for name in sorted(EXPERIMENTS):
            echo(f"{name:{width}s}  {experiment(name).SUMMARY}")
        return 0
    if args.name is None:
        raise ValueError(f"name an experiment (one of: {', '.join(sorted(EXPERIMENTS))}) or pass --list")
    experiment(args.name)  # an unknown name is an error before the folder is made
    seeds = None
    if args.seeds is not None:
        from hpsl.experiments.seeds import parse_seeds

        seeds = parse_seeds(args.seeds)  # a bad seed is an error before any work
    _writable_folder(default_out(args.name) if args.out is None else args.out, "--out")
    if seeds is not None:
        from hpsl.experiments.seeds import run_seeds

        run_seeds(args.name, seeds, out=default_out(args.name) if args.out is None else Path(args.out),
                  quick=args.quick, workers=args.workers, engine=args.engine, strategy=args.strategy, echo=echo)
        return 0
    run_experiment(args.name, quick=args.quick, workers=args.workers, engine=args.engine, out=args.out,
                   seed=args.seed, strategy=args.strategy, echo=echo)
    return 0


def _plugin(module: Any) -> Callable[[argparse.Namespace, Echo], int]:
    def run(args: argparse.Namespace, echo: Echo) -> int:
        return module.run(args)
    return run


# ------------------------------------------------------------------------- checks before work
def _try_writing(folder: Path, option: str) -> None:
    """Create and remove a file in ``folder``: a read-only or full disk is found now, not later."""
    try:
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".hpsl-write-test-"):
            pass
    except OSError as exc:
        raise CommandError(f"{option} {folder}: cannot write there ({exc.strerror or exc})") from exc


def _writable_folder(path: str | os.PathLike, option: str) -> Path:
    """Make the folder ``path`` (and its parents) and check that files can be written in it."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise CommandError(f"{option} {path} is a file, not a folder; name a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CommandError(f"{option} {path}: cannot make this folder ({exc.strerror or exc}"
                           f"{': ' + str(exc.filename) if exc.filename else ''})") from exc
    _try_writing(path, option)
    return path


def _writable_file(path: str | os.PathLike, option: str) -> Path:
    """Check that the file ``path`` can be written (its folder is made when missing)."""
    path = Path(path)
    if path.is_dir():
        raise CommandError(f"{option} {path} is a folder, not a file")
    _writable_folder(path.parent if str(path.parent) else Path("."), option)
    return path


def _whole(minimum: int, what: str):
    """An argparse type: a whole number >= ``minimum`` (``what`` names it in the error)."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = None
        if value is None or value < minimum:
            raise argparse.ArgumentTypeError(f"expected a {what} whole number, got {text!r}")
        return value
    return parse


def _real(minimum: float, what: str, *, strict: bool):
    """An argparse type: a finite number > ``minimum`` (``strict``) or >= it."""
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = None
        ok = value is not None and value == value and abs(value) != float("inf") \
            and (value > minimum if strict else value >= minimum)
        if not ok:
            raise argparse.ArgumentTypeError(f"expected a {what} number, got {text!r}")
        return value
    return parse


_positive_int = _whole(1, "positive")
_seed = _whole(0, "non-negative")
_positive = _real(0.0, "positive", strict=True)
_non_negative = _real(0.0, "non-negative", strict=False)


# ------------------------------------------------------------------------- the parser
class _Parser(argparse.ArgumentParser):
    """argparse with the command's error format: one ``hpsl: error:`` line, exit status 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        print(f"hpsl: error: {message} (see: {self.prog} --help)", file=sys.stderr)
        raise SystemExit(2)


class _Help(argparse.HelpFormatter):
    """Every option's help ends with its default (unless it has none or says it already)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        if ("(default" in text or default is None or default is False or default == argparse.SUPPRESS
                or not action.option_strings or action.nargs == 0):
            return text
        shown = " ".join(map(str, default)) if isinstance(default, (list, tuple)) else "%(default)s"
        return f"{text} (default: {shown})"


def _areas() -> tuple[list[str], str]:
    """The apartment's start and area names, and a help text listing them."""
    from hpsl.worlds.builtin import apartment

    description = apartment()
    labels = {r.name: r.label for r in description.regions}
    names = sorted({s.name for s in description.starts} | set(labels), key=lambda n: (len(n), n))
    return names, ", ".join(f"{n} ({labels[n]})" if labels.get(n) else n for n in names)


def _add_output_options(p: argparse.ArgumentParser) -> None:
    group = p.add_mutually_exclusive_group()
    group.add_argument("-v", "--verbose", dest="verbosity", action="store_const", const=1, default=0,
                       help="also print debug lines")
    group.add_argument("-q", "--quiet", dest="verbosity", action="store_const", const=-1,
                       help="print errors only")


def _apartment_options(apt: argparse.ArgumentParser) -> None:
    names, listing = _areas()
    apt.add_argument("--quick", action="store_true",
                     help="a first run in seconds: --sim fake --demos 3 --ticks 600 --starts 4 7 "
                          "--workers 1 (options given as well win)")
    apt.add_argument("--sim", choices=("dart", "fake"), default=None,
                     help="physics: DART or the pure-numpy fake world (default: dart)")
    apt.add_argument("--demos", type=_positive_int, default=None,
                     help="demonstrations per behavior (default: 10)")
    apt.add_argument("--ticks", type=_positive_int, default=None,
                     help="ticks (20 Hz) per closed-loop run (default: 900)")
    apt.add_argument("--starts", nargs="+", choices=names, metavar="AREA", default=None,
                     help=f"apartment areas to start the closed-loop runs from, of: {listing} "
                          "(default: 4 6 10 7)")
    apt.add_argument("--preset", choices=("controller", "paper"), default=None,
                     help="the built-in stack's observation layer: the controller preset or the papers' "
                          "defaults; refused with --stack (default: controller)")
    apt.add_argument("--timing", choices=("change", "fixed"), default=None,
                     help="the built-in stack learns the events where something changes, or every 20 Hz "
                          "event; refused with --stack (default: change)")
    apt.add_argument("--stack", default=None, metavar="SPEC.json",
                     help="train and run the stack this JSON spec describes (hpsl.Stack.from_spec: "
                          "layers, modules, seed; registered names, installed plugins too) instead of "
                          "the built-in two-layer stack; --preset and --timing are refused with it (the "
                          "spec sets its observation layer; examples/apartment_stack.json is the built-in one)")
    apt.add_argument("--workers", type=_positive_int, default=None,
                     help="worker processes for demonstrations, replays and runs; 1: all in this process "
                          "(default: one per core)")
    apt.add_argument("--out", default="hpsl-out", help="folder for demonstrations and recordings")
    apt.add_argument("--no-rerun", action="store_true", help="do not write .rrd recordings")
    apt.add_argument("--seed", type=_seed, default=0, help="seed of the teacher, the worlds and the stack")
    _add_output_options(apt)


def _version() -> str:
    from importlib import metadata

    import hpsl

    try:
        installed = metadata.version("hpsl")
    except metadata.PackageNotFoundError:
        installed = None
    where = Path(hpsl.__file__).resolve().parent
    return f"hpsl {hpsl.__version__} ({where}{'' if installed else ', not installed'})"


def _parser() -> argparse.ArgumentParser:
    apt = _Parser(prog="hpsl apartment", add_help=False, formatter_class=_Help)
    _apartment_options(apt)
    ap = _Parser(
        prog="hpsl", formatter_class=argparse.RawDescriptionHelpFormatter,
        description="hierarchical Predictive Sequence Learning: learn, recognize and reproduce robot "
                    "behaviors from demonstrations.\n\n"
                    "Bare `hpsl` runs the apartment job (`hpsl apartment`): a scripted teacher "
                    "demonstrates ToTV, Wake, ToKitchen and Serve in the DART apartment, a two-layer "
                    "stack learns them, recognizes held-out demonstrations and drives the robot from "
                    "four starts, writing rerun recordings to hpsl-out/ (about a minute). "
                    "`hpsl --quick` is a first run in seconds.",
        epilog="options of the apartment job (also after bare `hpsl`):\n"
               + apt.format_help().split("\n", 2)[-1].split("options:\n", 1)[-1]
               + "\n`hpsl COMMAND --help` shows a command's options.")
    ap.add_argument("--version", action="version", version=_version())
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")
    apt = sub.add_parser("apartment", help="the default job: learn, recognize and reproduce four "
                         "behaviors in the apartment", formatter_class=_Help,
                         description="The default job (bare `hpsl` runs it).")
    _apartment_options(apt)
    apt.set_defaults(func=_apartment)
    rec = sub.add_parser("recognize", formatter_class=_Help,
                         help="Paper V: recognize load-transport-unload's skills with PSLE, PSLH and "
                              "the switching recognizer (Khepera-like robot, corridor)")
    rec.add_argument("--demos", type=_positive_int, default=10, help="demonstrations per skill")
    rec.add_argument("--tests", type=_positive_int, default=10, help="whole-task runs to recognize")
    rec.add_argument("--nu", type=_positive_int, default=10, help="window of the comparison in symbols")
    rec.add_argument("--seed", type=_seed, default=0, help="seed of the teacher and the runs")
    _add_output_options(rec)
    rec.set_defaults(func=_recognize)
    sine = sub.add_parser("sine", formatter_class=_Help,
                          help="Paper IV's Case 3 sine and a small recognition example")
    sine.add_argument("--duration", type=_positive, default=200.0, help="seconds of sine")
    sine.add_argument("--noise", type=_non_negative, default=0.05, help="noise on the fuzzy patterns")
    sine.add_argument("--sigma2", type=_positive, default=0.5, help="σ² of the responsibility update")
    sine.add_argument("--seed", type=_seed, default=0, help="seed of the noise")
    sine.add_argument("--rrd", default=None, help="write the accumulated-error and library-size "
                      "curves (Paper IV figure 3) to this rerun file")
    _add_output_options(sine)
    sine.set_defaults(func=_sine)
    exp = sub.add_parser("experiment", formatter_class=_Help,
                         help="run one of the dissertation's experiments into a run folder")
    exp.add_argument("name", nargs="?", help="the experiment (see --list)")
    exp.add_argument("--list", action="store_true", help="list the experiments and exit")
    exp.add_argument("--quick", action="store_true", help="the short form (fake world, few trials)")
    exp.add_argument("--workers", type=_positive_int, default=None,
                     help="parallel workers for trials and demonstrations (default: one per core)")
    exp.add_argument("--engine", choices=("process", "ray"), default="process",
                     help="a local process pool or Ray tasks (needs hpsl[ray]; joins RAY_ADDRESS)")
    exp.add_argument("--out", default=None, help="the run folder (default: hpsl-out/experiments/NAME)")
    exp.add_argument("--seed", type=_seed, default=0, help="the experiment's seed (0 is a tuning seed)")
    exp.add_argument("--seeds", nargs="+", default=None, metavar="S",
                     help="run once per seed into OUT/seed-S and pool the tables (per-seed counts, pooled rate, "
                          "95%% interval); 'report' stands for the report seeds "
                          "(hpsl.experiments.seeds.REPORT_SEEDS), 'tuning' for the tuning seeds")
    exp.add_argument("--strategy", choices=("contexts", "paper7", "paper6"), default=None,
                     help="control-recognition: the observation layer's match-set rule (default: contexts, "
                          "the controller preset's; paper7: Paper VII's literal rule)")
    _add_output_options(exp)
    exp.set_defaults(func=_experiment)
    for name, (module, help_text) in _PLUGINS.items():
        mod = importlib.import_module(module)  # these modules import dartpy/rerun only when run
        p = sub.add_parser(name, help=help_text, formatter_class=_Help)
        mod.configure_parser(p)
        p.set_defaults(func=_plugin(mod), verbosity=0)
    return ap


def _with_command(argv: list[str]) -> list[str]:
    """``argv`` with the default command ``apartment`` put in where none is named.

    ``-v``/``-q`` before a command name move after it (``hpsl -q sine`` = ``hpsl sine -q``).
    """
    lead = []
    while argv and argv[0] in _VERBOSITY:
        lead.append(argv.pop(0))
    if argv and argv[0] in (*_COMMANDS, "-h", "--help", "--version"):
        return argv[:1] + lead + argv[1:] if argv[0] in _COMMANDS else argv
    return ["apartment", *lead, *argv]


class _Interrupted(KeyboardInterrupt):
    """Raised by the SIGINT handler (a KeyboardInterrupt: no `except Exception` swallows it, and
    code that ends cleanly on Ctrl-C, as teleoperation does, sees it as one)."""


def main(argv: list[str] | None = None) -> int:
    argv = _with_command(list(sys.argv[1:] if argv is None else argv))
    args = _parser().parse_args(argv)
    output = _Output(getattr(args, "verbosity", 0))
    interrupted = []

    def on_sigint(signum: int, frame: Any) -> None:
        interrupted.append(True)
        raise _Interrupted()

    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGINT, on_sigint)
    try:
        return int(args.func(args, output.echo) or 0)
    except (_Interrupted, KeyboardInterrupt):
        output.close()
        print("hpsl: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # stdout's reader has gone (``hpsl | head``): no more output, no traceback at exit
        output.close()
        try:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return 141  # 128 + SIGPIPE, as a shell reports it
    except (HpslError, ValueError, KeyError, OSError) as exc:
        output.close()
        if interrupted:  # Ctrl-C inside compiled code can surface as another error
            print("hpsl: interrupted", file=sys.stderr)
            return 130
        # bad input (an unknown start, a corrupt file, a folder that cannot be written): one line
        print(f"hpsl: error: {_describe(exc)}", file=sys.stderr)
        return 2
    except BaseException:
        output.close()
        if interrupted:
            print("hpsl: interrupted", file=sys.stderr)
            return 130
        raise
    finally:
        output.close()
        if previous is not None:
            signal.signal(signal.SIGINT, previous)


def _describe(exc: BaseException) -> str:
    """One line for an error: a ``KeyError``'s message, an ``OSError``'s reason and path."""
    if isinstance(exc, KeyError) and exc.args:
        return str(exc.args[0])
    if isinstance(exc, OSError) and exc.strerror:
        where = f"{exc.filename}: " if exc.filename else ""
        return f"{where}{exc.strerror}"
    return " ".join(str(exc).split("\n"))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
