"""The ``hpsl`` command.

``hpsl`` alone runs the default job, ``hpsl apartment``: the scripted teacher
demonstrates four behaviors in the DART apartment, a two-layer stack learns them,
recognizes held-out demonstrations and drives the robot (see :mod:`hpsl.jobs`).
``hpsl experiment NAME`` runs one of the dissertation's experiments into a run folder
(:mod:`hpsl.experiments`; ``hpsl experiment --list`` names them); ``hpsl sine`` and
``hpsl recognize`` are the ``sine`` and ``recognition`` experiments' jobs with their own
options; ``hpsl teleop`` records a demonstration by hand.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from hpsl.errors import HpslError

# subcommand -> module with configure_parser(parser) and run(args) -> int
_PLUGINS = {
    "teleop": ("hpsl.teleop", "drive a robot from the keyboard and record a demonstration"),
}


def _sine(args: argparse.Namespace) -> int:
    from hpsl.experiments.sine import sine_job

    sine_job(duration=args.duration, noise=args.noise, sigma2=args.sigma2, seed=args.seed, rrd=args.rrd)
    return 0


def _apartment(args: argparse.Namespace) -> int:
    from hpsl.experiments.apartment import apartment_job

    apartment_job(sim=args.sim, demos_per_behavior=args.demos, ticks=args.ticks,
                  starts=tuple(args.starts), out=args.out, seed=args.seed, preset=args.preset,
                  timing=args.timing, rerun=not args.no_rerun)
    return 0


def _recognize(args: argparse.Namespace) -> int:
    from hpsl.experiments.recognition import corridor_recognition_job

    corridor_recognition_job(demos_per_skill=args.demos, tests=args.tests, nu=args.nu, seed=args.seed)
    return 0


def _experiment(args: argparse.Namespace) -> int:
    from hpsl.experiments import EXPERIMENTS, experiment, run_experiment

    if args.list:
        width = max(map(len, EXPERIMENTS))
        for name in sorted(EXPERIMENTS):
            print(f"{name:{width}s}  {experiment(name).SUMMARY}")
        return 0
    if args.name is None:
        raise ValueError(f"name an experiment (one of: {', '.join(sorted(EXPERIMENTS))}) or pass --list")
    run_experiment(args.name, quick=args.quick, workers=args.workers, engine=args.engine, out=args.out,
                   seed=args.seed, strategy=args.strategy)
    return 0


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


_positive_int = _whole(1, "positive")
_seed = _whole(0, "non-negative")


class _Parser(argparse.ArgumentParser):
    """argparse with the command's error format: one ``hpsl: error:`` line, exit status 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        print(f"hpsl: error: {message} (see: {self.prog} --help)", file=sys.stderr)
        raise SystemExit(2)


def _parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="hpsl", description="hierarchical Predictive Sequence Learning")
    sub = ap.add_subparsers(dest="command")
    apt = sub.add_parser("apartment", help="the default job: learn, recognize and reproduce four "
                         "behaviors in the apartment")
    apt.add_argument("--sim", choices=("dart", "fake"), default="dart", help="physics (default: dart)")
    apt.add_argument("--demos", type=int, default=10, help="demonstrations per behavior (default 10)")
    apt.add_argument("--ticks", type=int, default=900, help="ticks per closed-loop run (default 900)")
    apt.add_argument("--starts", nargs="+", default=["4", "6", "10", "7"],
                     help="apartment areas to start the closed-loop runs from")
    apt.add_argument("--preset", choices=("controller", "paper"), default="controller",
                     help="observation layer settings (default: the controller preset)")
    apt.add_argument("--timing", choices=("change", "fixed"), default="change",
                     help="train on events where something changes (default) or on every 20 Hz event")
    apt.add_argument("--out", default="hpsl-out", help="folder for demonstrations and recordings")
    apt.add_argument("--no-rerun", action="store_true", help="do not write .rrd recordings")
    apt.add_argument("--seed", type=int, default=0)
    apt.set_defaults(func=_apartment)
    rec = sub.add_parser("recognize", help="Paper V: recognize load-transport-unload's skills "
                         "with PSLE and PSLH (Khepera-like robot, corridor)")
    rec.add_argument("--demos", type=int, default=10, help="demonstrations per skill (default 10)")
    rec.add_argument("--tests", type=int, default=10, help="whole-task runs to recognize (default 10)")
    rec.add_argument("--nu", type=int, default=10, help="window of the comparison in symbols (default 10)")
    rec.add_argument("--seed", type=int, default=0)
    rec.set_defaults(func=_recognize)
    sine = sub.add_parser("sine", help="Paper IV's Case 3 sine and a small recognition example")
    sine.add_argument("--duration", type=float, default=200.0, help="seconds of sine (default 200)")
    sine.add_argument("--noise", type=float, default=0.05, help="noise on the fuzzy patterns")
    sine.add_argument("--sigma2", type=float, default=0.5, help="σ² of the responsibility update")
    sine.add_argument("--seed", type=int, default=0)
    sine.add_argument("--rrd", default=None, help="write the accumulated-error and library-size "
                      "curves (Paper IV figure 3) to this rerun file")
    sine.set_defaults(func=_sine)
    exp = sub.add_parser("experiment", help="run one of the dissertation's experiments into a run folder")
    exp.add_argument("name", nargs="?", help="the experiment (see --list)")
    exp.add_argument("--list", action="store_true", help="list the experiments and exit")
    exp.add_argument("--quick", action="store_true", help="the short form (fake world, few trials)")
    exp.add_argument("--workers", type=_positive_int, default=None,
                     help="parallel workers for trials and demonstrations (default: one per core)")
    exp.add_argument("--engine", choices=("process", "ray"), default="process",
                     help="a local process pool (default) or Ray tasks (needs hpsl[ray]; joins RAY_ADDRESS)")
    exp.add_argument("--out", default=None, help="the run folder (default hpsl-out/experiments/NAME)")
    exp.add_argument("--seed", type=_seed, default=0, help="the experiment's seed (default 0)")
    exp.add_argument("--strategy", choices=("contexts", "paper7", "paper6"), default=None,
                     help="control-recognition: the observation layer's match-set rule (default: contexts, "
                          "the controller preset's; paper7: Paper VII's literal rule)")
    exp.set_defaults(func=_experiment)
    for name, (module, help_text) in _PLUGINS.items():
        mod = importlib.import_module(module)  # these modules import dartpy/rerun only when run
        p = sub.add_parser(name, help=help_text)
        mod.configure_parser(p)
        p.set_defaults(func=mod.run)
    return ap


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or (argv[0].startswith("-") and argv[0] not in ("-h", "--help")):
        argv.insert(0, "apartment")  # the default job, with its own options
    args = _parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (HpslError, ValueError, KeyError, FileNotFoundError) as exc:
        # bad input (an unknown start, a corrupt file, ...): say what is wrong, no traceback
        message = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
        print(f"hpsl: error: {message}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
