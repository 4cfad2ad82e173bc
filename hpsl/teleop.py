"""Keyboard teleoperation: a person drives the robot from the terminal and records a demonstration.

Keys (read raw, one at a time, no Enter needed)::

    w  faster forward        s  slower / backwards
    a  turn more to the left d  turn more to the right
    space  stop              q  finish and save (Ctrl-C too)

Each key press changes the commanded speed or turn rate by one joypad step (an
eighth of the robot's limit); the command is held until the next key, and every
control period (20 Hz for the Kompai-like robot) records one event. The key source
is injectable (:class:`ScriptedKeys` plays a fixed sequence, as the tests and
``--keys`` do). With ``--rerun`` the run streams live to the rerun viewer
(``--rerun spawn``) or to an ``.rrd`` file; rerun is imported only then.

Wired as ``hpsl teleop`` through :func:`configure_parser` and :func:`run`.
"""

from __future__ import annotations

import argparse
import math
import os
import select
import sys
import time
from pathlib import Path
from typing import Any, Iterable, Protocol, Sequence, TextIO

import attrs
import numpy as np

from hpsl.demos import Demonstration, load_demonstrations, rescue_demonstrations, save_demonstrations
from hpsl.errors import require
from hpsl.robots import KheperaLike, KompaiLike
from hpsl.robots.base import RangeRobot
from hpsl.worlds import WorldDescription, apartment, corridor, room
from hpsl.worlds.fake import FakeWorld

#: How many key presses take the command from zero to the robot's limit.
STEPS_TO_LIMIT = 8
QUIT = "q"
KEYS_HELP = "w/s: faster/slower, a/d: turn left/right, space: stop, q (or Ctrl-C): finish and save"
#: How long closing a rerun stream may wait for a viewer that does not answer.
CLOSE_TIMEOUT = 5.0


class KeySource(Protocol):
    """Where key presses come from."""

    def keys(self, timeout: float) -> list[str]:
        """The keys pressed during the next ``timeout`` seconds (may return early)."""
        ...


class ScriptedKeys:
    """Plays a fixed key sequence: entry ``k`` holds the keys pressed in control period ``k``.

    ``script`` is a sequence of strings (each possibly empty or several keys) or one
    string whose characters are one period each, ``.`` meaning no key. When the script
    runs out it presses ``q``.
    """

    def __init__(self, script: str | Sequence[str]) -> None:
        if isinstance(script, str):
            script = ["" if c == "." else c for c in script]
        self._script = list(script)
        self._next = 0

    def keys(self, timeout: float) -> list[str]:
        if self._next >= len(self._script):
            return [QUIT]
        pressed = list(self._script[self._next])
        self._next += 1
        return pressed


class TerminalKeys:
    """Reads single key presses from a terminal in cbreak mode (no echo, no Enter).

    Use as a context manager; the terminal settings are restored on exit, also on
    errors and Ctrl-C.
    """

    def __init__(self, stream: TextIO | None = None) -> None:
        self._stream = stream if stream is not None else sys.stdin
        self._saved: Any = None

    def __enter__(self) -> "TerminalKeys":
        import termios
        import tty

        if not self._stream.isatty():
            raise RuntimeError("keyboard teleoperation needs a terminal on stdin "
                               "(or pass --keys to play a key script)")
        fd = self._stream.fileno()
        self._saved = termios.tcgetattr(fd)
        tty.setcbreak(fd)
        return self

    def __exit__(self, *exc: object) -> None:
        import termios

        if self._saved is not None:
            termios.tcsetattr(self._stream.fileno(), termios.TCSADRAIN, self._saved)
            self._saved = None

    def keys(self, timeout: float) -> list[str]:
        deadline = time.monotonic() + max(0.0, timeout)
        pressed: list[str] = []
        fd = self._stream.fileno()
        while True:
            left = deadline - time.monotonic()
            ready, _, _ = select.select([fd], [], [], max(0.0, left))
            if ready:
                ch = os.read(fd, 1).decode("utf-8", errors="ignore")
                pressed.append(ch)
                if ch == QUIT:
                    return pressed
            if left <= 0:
                return pressed


class Joypad:
    """Turns key presses into a held ``(v, omega)`` command in quantized steps."""

    def __init__(self, robot: RangeRobot) -> None:
        self.robot = robot
        self.v = 0.0
        self.omega = 0.0
        self.dv = robot.max_speed / STEPS_TO_LIMIT
        self.dw = robot.max_turn / STEPS_TO_LIMIT

    def press(self, key: str) -> bool:
        """Apply one key; return False for ``q`` (finish)."""
        if key == QUIT:
            return False
        if key == "w":
            self.v = min(self.v + self.dv, self.robot.max_speed)
        elif key == "s":
            self.v = max(self.v - self.dv, -self.robot.max_speed)
        elif key == "a":
            self.omega = min(self.omega + self.dw, self.robot.max_turn)
        elif key == "d":
            self.omega = max(self.omega - self.dw, -self.robot.max_turn)
        elif key == " ":
            self.v = self.omega = 0.0
        # rounding keeps the levels exact after many presses (no float drift)
        self.v = self.dv * round(self.v / self.dv)
        self.omega = self.dw * round(self.omega / self.dw)
        return True

    def command(self) -> np.ndarray:
        return self.robot.from_unicycle(self.v, self.omega)


class RerunStream:
    """Streams a robot run to rerun on an explicit recording (never the global one).

    Entities: ``world/boxes`` and ``world/regions`` (static), ``robot/body``,
    ``robot/heading``, ``robot/rays`` (each sensor ray to where it ends), ``command/<name>``
    and ``sensors/<name>`` scalars, on the ``step`` sequence timeline and the ``time``
    timeline in seconds.
    """

    def __init__(self, recording: Any, description: WorldDescription, env: Any) -> None:
        self.rr = require("rerun", "rerun-sdk", "streaming teleoperation to rerun")
        self.rec = recording
        self.env = env
        self._log_world(description)

    def _log_world(self, desc: WorldDescription) -> None:
        rr = self.rr
        strips = []
        for b in desc.boxes:
            c, s = math.cos(b.yaw), math.sin(b.yaw)
            hx, hy = b.size[0] / 2, b.size[1] / 2
            corners = [(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy), (-hx, -hy)]
            strips.append([(b.center[0] + c * x - s * y, b.center[1] + s * x + c * y)
                           for x, y in corners])
        self.rec.log("world/boxes", rr.LineStrips2D(strips), static=True)
        if desc.regions:
            self.rec.log("world/regions", rr.Boxes2D(
                mins=[r.min for r in desc.regions],
                sizes=[(r.max[0] - r.min[0], r.max[1] - r.min[1]) for r in desc.regions],
                labels=[f"{r.name} {r.label}".strip() for r in desc.regions]), static=True)

    def close(self, timeout: float = CLOSE_TIMEOUT) -> str | None:
        """Flush what was logged and finish the stream (the .rrd file, or the viewer
        connection), waiting at most ``timeout`` seconds; the problem, or ``None``.

        A viewer that never came up (``--rerun spawn`` with no display) must not hang
        the command after the drive.
        """
        try:
            self.rec.flush(timeout_sec=timeout)
        except Exception as exc:  # rerun raises RuntimeError for a stream it could not deliver
            problem = " ".join(str(exc).split())
        else:
            problem = None
        try:
            self.rec.disconnect()
        except Exception as exc:
            problem = problem or " ".join(str(exc).split())
        return problem

    def log(self, step: int, event: np.ndarray) -> None:
        rr, env = self.rr, self.env
        self.rec.set_time("step", sequence=step)
        self.rec.set_time("time", duration=step * env.dt)
        x, y, th = env.pose
        r = env.robot.radius
        self.rec.log("robot/body", rr.Points2D([(x, y)], radii=[r]))
        self.rec.log("robot/heading", rr.Arrows2D(origins=[(x, y)],
                                                  vectors=[(r * math.cos(th), r * math.sin(th))]))
        dist = np.minimum(env.ray_distances(), env.robot.ray_reach)
        ang = env.world_angles(env.pose)
        ends = np.stack([x + dist * np.cos(ang), y + dist * np.sin(ang)], axis=1)
        self.rec.log("robot/rays", rr.LineStrips2D([[(x, y), tuple(e)] for e in ends]))
        lay = env.layout
        for k, name in enumerate(lay.names):
            group = "command" if k < lay.n_action else "sensors"
            self.rec.log(f"{group}/{name}", rr.Scalars(float(event[k])))


def teleoperate(env: Any, keys: KeySource, label: str = "teleop", max_seconds: float = 600.0,
                realtime: bool = True, stream: RerunStream | None = None, start: Any = None,
                seed: int | None = None, status: TextIO | None = None) -> Demonstration:
    """Drive ``env`` from ``keys`` until ``q``, Ctrl-C or ``max_seconds``; return the demonstration.

    With ``realtime`` each control period waits for keys for its full duration, as a
    person needs; without, periods run back to back (scripted keys). Ctrl-C ends the
    drive like ``q``: what was driven is returned, not lost. The demonstration records
    the robot's pose and the time at every event, the world's name, ``start`` (when a
    name), the start pose and ``seed`` (the sensor noise's).
    """
    steps = _control_periods(max_seconds, env.dt)
    pad = Joypad(env.robot)
    events = [env.reset(seed=seed, start=start)]
    poses, times = [env.pose], [env.time]
    if stream is not None:
        stream.log(0, events[0])
    next_tick = time.monotonic()
    try:
        for step in range(1, steps + 1):
            timeout = max(0.0, next_tick + env.dt - time.monotonic()) if realtime else 0.0
            go_on = all(pad.press(k) for k in keys.keys(timeout))
            if not go_on:
                break
            next_tick += env.dt
            event = env.step(pad.command())
            events.append(event)
            poses.append(env.pose)
            times.append(env.time)
            if stream is not None:
                stream.log(step, event)
            if status is not None:
                x, y, th = env.pose
                status.write(f"\rt={env.time:6.1f}s v={pad.v:+.2f} w={pad.omega:+.2f} "
                             f"pose=({x:.2f}, {y:.2f}, {th:+.2f}){' BUMP' if env.bumped else '    '}")
                status.flush()
    except KeyboardInterrupt:
        pass  # Ctrl-C finishes the drive; the events so far are the demonstration
    if status is not None:
        status.write("\n")
    n = min(len(events), len(poses), len(times))  # Ctrl-C may fall between the three appends
    if start is None and env.description.starts:  # reset's default: the world's first start
        start = env.description.starts[0].name
    return Demonstration(label=label, events=np.array(events[:n]), layout=env.layout,
                         rate=1.0 / env.dt, step_labels=(label,) * n, poses=np.array(poses[:n]),
                         timestamps=np.array(times[:n]), world=env.description.name,
                         start=start if isinstance(start, str) else None, start_pose=poses[0], seed=seed)


# -- command line ---------------------------------------------------------------------------
WORLDS = {"apartment": apartment, "corridor": corridor, "room": room}
ROBOTS = {"kompai": KompaiLike, "khepera": KheperaLike}


def configure_parser(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the ``hpsl teleop`` options to ``parser``."""
    parser.description = "Drive a simulated robot from the keyboard and record a demonstration."
    parser.epilog = f"Keys: {KEYS_HELP}."
    parser.add_argument("--world", default="apartment",
                        help="apartment, corridor, room, a world description .json file, or "
                             "a URDF/SDF/.skel file (its boxes) (default: apartment)")
    parser.add_argument("--robot", choices=sorted(ROBOTS), default=None,
                        help="default: khepera in the corridor world, kompai elsewhere")
    parser.add_argument("--sim", choices=("dart", "fake"), default="dart",
                        help="DART physics or the pure-numpy fake world (default: dart)")
    parser.add_argument("--start", default=None, help="start or region name of the world")
    parser.add_argument("--label", default="teleop", help="behavior label of the demonstration")
    parser.add_argument("--out", type=Path, default=Path("demos.npz"),
                        help="demonstrations file; an existing one is appended to "
                             "(default: demos.npz)")
    parser.add_argument("--seconds", type=_positive_seconds, default=600.0, help="longest recording")
    parser.add_argument("--seed", type=_seed, default=0, help="seeds the sensor noise")
    parser.add_argument("--rerun", default=None, metavar="spawn|FILE.rrd",
                        help="stream live to a spawned rerun viewer, or to an .rrd file")
    parser.add_argument("--keys", default=None, metavar="SCRIPT",
                        help="play these keys instead of reading the keyboard, one character "
                             "per control period, '.' for none")
    return parser


def _control_periods(seconds: float, dt: float) -> int:
    """The control periods ``seconds`` lasts; ``ValueError`` if not even one (a recording
    of the start event alone is not a demonstration ``learn`` accepts)."""
    steps = int(round(seconds / dt)) if math.isfinite(seconds) and seconds > 0 else 0
    if steps < 1:
        raise ValueError(f"--seconds {seconds:g} is shorter than one control period ({dt:g} s): "
                         "nothing would be recorded")
    return steps


def _positive_seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a positive number of seconds, got {text!r}")
    return value


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative whole number, got {text!r}")
    return value


def _check_label(label: str, env: Any) -> None:
    """Refuse a label the demonstration file could not hold, before anyone drives."""
    try:
        Demonstration(label=label, events=np.zeros((1, env.layout.dim)), layout=env.layout,
                      rate=1.0 / env.dt, step_labels=(label,))
    except ValueError as exc:
        raise ValueError(f"--label {label!r}: {exc}. Nothing was recorded.") from exc


def _check_display(target: str) -> None:
    """``--rerun spawn`` needs a display for the viewer; say so before driving, not after."""
    if target != "spawn" or not sys.platform.startswith("linux"):
        return
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise ValueError("--rerun spawn needs a display for the viewer and none is set (DISPLAY, "
                         "WAYLAND_DISPLAY); record to a file instead, e.g. --rerun drive.rrd, and view "
                         "it in a browser with: rerun --web-viewer drive.rrd. Nothing was recorded.")


def _world(spec: str) -> WorldDescription:
    if spec in WORLDS:
        return WORLDS[spec]()
    path = Path(spec)
    if path.suffix.lower() in (".urdf", ".sdf", ".world", ".skel"):
        from hpsl.worlds.dart import description_from_file

        return description_from_file(path)
    if path.suffix == ".json" or path.exists():
        return WorldDescription.load(path)
    raise ValueError(f"unknown world {spec!r}: use {sorted(WORLDS)}, a .json world description "
                     "or a URDF/SDF file")


def build_environment(world: str, robot: str | None, sim: str, seed: int | None) -> Any:
    """The environment the options name (shared with scripts)."""
    desc = _world(world)
    name = robot or ("khepera" if desc.name == "corridor" else "kompai")
    if name not in ROBOTS:
        raise ValueError(f"unknown robot {name!r}; known: {sorted(ROBOTS)}")
    body = ROBOTS[name]()
    if sim == "dart":
        from hpsl.worlds.dart import DartWorld

        return DartWorld(desc, robot=body, seed=seed, start=_first_start(desc))
    if sim == "fake":
        return FakeWorld(desc, robot=body, seed=seed, start=_first_start(desc))
    raise ValueError(f"unknown simulator {sim!r}; use 'dart' or 'fake'")


def _first_start(desc: WorldDescription) -> Any:
    """The world's first start, else its first region, else the middle of its floor."""
    if desc.starts:
        return None
    if desc.regions:
        return desc.regions[0].name
    x0, y0, x1, y1 = desc.bounds
    return ((x0 + x1) / 2, (y0 + y1) / 2, 0.0)


def _open_stream(target: str, env: Any) -> RerunStream:
    rr = require("rerun", "rerun-sdk", "streaming teleoperation to rerun")
    rec = rr.RecordingStream("hpsl_teleop")
    if target == "spawn":
        rec.spawn()
    else:
        rec.save(target)
    return RerunStream(rec, env.description, env)


def _error(text: str) -> None:
    print(f"hpsl: error: {text}", file=sys.stderr)


def run(args: argparse.Namespace, keys: KeySource | None = None,
        status: TextIO | None = None) -> int:
    """Run ``hpsl teleop``; return the exit status. ``keys`` overrides the keyboard.

    Everything that can be checked is checked before driving (the world, ``--out``,
    ``--label``, the rerun target); the demonstration is saved before the rerun
    stream is closed, and if ``--out`` cannot be written it is rescued next to it.
    """
    try:
        env = build_environment(args.world, args.robot, args.sim, args.seed)
        _check_label(args.label, env)
        _control_periods(args.seconds, env.dt)
        # Read --out and open the rerun target before driving, so a bad file or
        # target is reported while nothing has been recorded yet.
        earlier = _earlier_demonstrations(args.out)
        if args.rerun:
            _check_display(args.rerun)
    except (ValueError, KeyError, OSError) as exc:
        _error(str(exc.args[0]) if isinstance(exc, KeyError) and exc.args else str(exc))
        return 2
    try:
        stream = _open_stream(args.rerun, env) if args.rerun else None
    except (RuntimeError, OSError, ImportError) as exc:
        _error(f"cannot stream to rerun target {args.rerun!r}: {exc}")
        return 2
    scripted = keys is not None or args.keys is not None
    source = keys if keys is not None else ScriptedKeys(args.keys) if args.keys is not None \
        else None
    out = status if status is not None else (None if scripted else sys.stderr)
    try:
        if source is None:
            print(f"Driving the {env.robot.name} robot in {env.description.name}. {KEYS_HELP}",
                  file=sys.stderr)
            with TerminalKeys() as terminal:
                demo = teleoperate(env, terminal, args.label, args.seconds, realtime=True,
                                   stream=stream, start=args.start, status=out)
        else:
            demo = teleoperate(env, source, args.label, args.seconds, realtime=False,
                               stream=stream, start=args.start, status=out)
    except (RuntimeError, ValueError, KeyError) as exc:
        if stream is not None:
            stream.close()
        _error(str(exc))
        return 2
    if demo.seed is None:  # the environment's sensor noise was seeded with --seed when it was built
        demo = attrs.evolve(demo, seed=args.seed)
    code = _save(demo, earlier, args.out)  # saved first: closing the stream may fail or wait
    if stream is not None:
        problem = stream.close()
        if problem is not None:
            print(f"hpsl teleop: warning: the rerun stream to {args.rerun!r} could not be finished "
                  f"({problem}); the demonstration is saved" if code == 0 else
                  f"hpsl teleop: warning: the rerun stream to {args.rerun!r} could not be finished "
                  f"({problem})", file=sys.stderr)
    return code


def _save(demo: Demonstration, earlier: list[Demonstration], path: Path) -> int:
    """Append ``demo`` to ``path``, or rescue it into a sibling file; the exit status."""
    try:
        save_demonstrations(path, earlier + [demo])
    except (OSError, ValueError) as exc:
        rescue = rescue_demonstrations(path, [demo])
        kept = f"the demonstration just recorded is in {rescue}" if rescue is not None \
            else "the demonstration could not be saved anywhere"
        _error(f"could not save to {path}: {exc}; {kept}")
        return 1
    print(f"recorded {len(demo)} events ({demo.duration:.1f} s) as {demo.label!r}; "
          f"{path} now holds {len(earlier) + 1} demonstration(s)")
    return 0


def _earlier_demonstrations(path: Path) -> list[Demonstration]:
    """The demonstrations already in ``path`` (none if it does not exist yet)."""
    if not path.exists():
        return []
    if not path.is_file():
        raise ValueError(f"--out {path} is not a file")
    try:
        return load_demonstrations(path)
    except ValueError as exc:  # FileFormatError: refuse to append to, or overwrite, it
        raise ValueError(f"--out {path} cannot be appended to ({exc}); give another file "
                         "or move this one away. Nothing was recorded.") from exc


def main(argv: Iterable[str] | None = None) -> int:
    """Run teleoperation on its own: ``python -m hpsl.teleop ...``."""
    parser = configure_parser(argparse.ArgumentParser(prog="hpsl teleop"))
    return run(parser.parse_args(None if argv is None else list(argv)))


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
