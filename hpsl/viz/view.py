"""Saved demonstrations in rerun (``hpsl view demonstrations.npz``).

One file of demonstrations (:func:`hpsl.demos.load_demonstrations`) becomes one rerun
recording, named after the file. Its episodes follow one another on the ``tick`` and
``sim_time`` timelines (so scrubbing walks through all of them, as a dataset viewer
does); the ``frame`` timeline counts steps within an episode. Entities:

``episode/label``, ``episode/step``
    State lanes: the episode (``"3: ToTV"``) and, where the file has step labels, the
    behavior in charge at each step, one fixed colour per behavior.
``episode/log``
    One text line per episode: its index, label, length, rate, world, start and seed.
``command/<name>``
    The action dimensions ``u_{t-1}`` (the layout's first ``n_action`` names).
``laser/nearest``, ``laser/beams``
    The nearest range and every beam as a bar chart per step (dimensions named ``laser*``).
``observation/<name>``
    The other observation dimensions.
``world/map/boxes``, ``world/map/areas``
    The map (static), where the world is known: the built-in world the demonstrations
    name, or the one given (``--world``).
``world/paths``
    Every episode's path (static), in its behavior's colour.
``world/path``, ``world/start``
    The current episode's path and start (one row at its first tick).
``world/robot``, ``world/heading``
    The robot's pose at each step.

The map entities need demonstrations that recorded poses (the teacher's and
``hpsl teleop``'s do since format version 2). rerun is imported on use.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from hpsl.errors import require

__all__ = ["configure_parser", "demonstrations_blueprint", "run", "view_demonstrations"]


def _rerun() -> Any:
    return require("rerun", "rerun-sdk", "viewing demonstrations in rerun")


def demonstrations_blueprint(has_laser: bool, has_other: bool, has_map: bool = False) -> Any:
    """The layout: episodes and step labels as lanes, then commands, laser and other
    dimensions; with ``has_map``, the map with every episode's path on the left."""
    rrb = _rerun().blueprint
    lanes = rrb.StateTimelineView(name="Episode and behavior in charge", origin="/episode")
    log = rrb.TextLogView(name="Episodes", origin="/episode/log")
    rows: list[Any] = [lanes if has_map else rrb.Horizontal(lanes, log, column_shares=[2, 1]),
                       rrb.TimeSeriesView(name="Commands u(t-1)", origin="/command")]
    shares = [1, 2]
    if has_laser:
        rows.append(rrb.Horizontal(
            rrb.TimeSeriesView(name="Nearest laser range (m)", origin="/laser/nearest"),
            rrb.BarChartView(name="Laser beams (m) at the time cursor", origin="/laser/beams")))
        shares.append(2)
    if has_other:
        rows.append(rrb.TimeSeriesView(name="Other observations", origin="/observation"))
        shares.append(2)
    plots = rrb.Vertical(*rows, row_shares=shares)
    if not has_map:
        return rrb.Blueprint(plots, collapse_panels=True)
    world = rrb.Spatial2DView(name="Map: every episode's path, the current one bright, the robot", origin="/world")
    return rrb.Blueprint(rrb.Horizontal(rrb.Vertical(world, log, row_shares=[3, 1]), plots, column_shares=[2, 3]),
                         collapse_panels=True)


def _log_paths(rec: Any, demos: Sequence[Any], colors: Any, world: Any) -> None:
    """The map, every episode's path (static) and the robot along each (per tick)."""
    from hpsl.viz.rerun_sink import log_map

    rr = _rerun()
    if world is not None:
        log_map(rec, world)
    posed = [(i, d) for i, d in enumerate(demos) if d.poses is not None]
    rec.log("world/paths", rr.LineStrips2D([d.poses[:, :2] for _, d in posed],
                                           colors=[(*colors(d.label), 110) for _, d in posed], radii=[0.02]),
            static=True)
    rec.log("world/robot", rr.Points2D.from_fields(radii=[0.2], colors=[(255, 255, 255)]), static=True)
    rec.log("world/heading", rr.Arrows2D.from_fields(colors=[(255, 200, 0)], radii=[0.05]), static=True)


def _log_demonstrations(rec: Any, demos: Sequence[Any], world: Any = None) -> None:
    from hpsl.viz.colors import UNDECIDED_COLOR, BehaviorColors

    rr = _rerun()
    colors = BehaviorColors(d.label for d in demos)
    for d in demos:
        for label in d.step_labels or ():
            colors(label)
    # one fixed colour per behavior in the lanes: an episode "3: ToTV" in ToTV's
    episodes = [f"{i}: {d.label}" for i, d in enumerate(demos)]
    rec.log("episode/label", rr.StateConfiguration(values=episodes, colors=[colors(d.label) for d in demos]),
            static=True)
    nothing = "(no step labels)"
    rec.log("episode/step", rr.StateConfiguration(values=[*colors.names, nothing],
                                                  colors=[colors(n) for n in colors.names] + [UNDECIDED_COLOR]),
            static=True)
    if any(d.poses is not None for d in demos):
        _log_paths(rec, demos, colors, world)
    tick0, t0 = 0, 0.0
    for i, demo in enumerate(demos):
        n, layout = len(demo), demo.layout
        ticks = np.arange(tick0, tick0 + n, dtype=np.int64)
        times = t0 + demo.times
        indexes = [rr.TimeColumn("tick", sequence=ticks), rr.TimeColumn("sim_time", duration=times),
                   rr.TimeColumn("frame", sequence=np.arange(n, dtype=np.int64))]
        rec.set_time("tick", sequence=tick0)
        rec.set_time("sim_time", duration=t0)
        rec.set_time("frame", sequence=0)
        rec.log("episode/label", rr.StateChange(state=[episodes[i]]))
        rec.log("episode/log", rr.TextLog(_describe(i, demo, tick0)))
        if demo.poses is not None:
            rec.log("world/path", rr.LineStrips2D([demo.poses[:, :2]], colors=[colors(demo.label)], radii=[0.04]))
            start = demo.start_pose if demo.start_pose is not None else tuple(demo.poses[0])
            rec.log("world/start", rr.Points2D([start[:2]], radii=[0.12], colors=[colors(demo.label)],
                                               labels=[f"start {demo.start}" if demo.start else "start"]))
            xy, heading = demo.poses[:, :2], demo.poses[:, 2]
            rr.send_columns("world/robot", indexes=indexes, columns=rr.Points2D.columns(positions=xy).partition(
                np.ones(n, dtype=int)), recording=rec)
            arrows = 0.5 * np.column_stack([np.cos(heading), np.sin(heading)])
            rr.send_columns("world/heading", indexes=indexes, columns=rr.Arrows2D.columns(
                origins=xy, vectors=arrows).partition(np.ones(n, dtype=int)), recording=rec)
        if demo.step_labels is None:
            rec.log("episode/step", rr.StateChange(state=[nothing]))
        else:
            labels = demo.step_labels
            changes = [k for k in range(n) if k == 0 or labels[k] != labels[k - 1]]
            for k in changes:
                rec.set_time("tick", sequence=int(ticks[k]))
                rec.set_time("sim_time", duration=float(times[k]))
                rec.set_time("frame", sequence=k)
                rec.log("episode/step", rr.StateChange(state=[labels[k]]))
        ev = demo.events
        laser = [k for k, name in enumerate(layout.names) if name.startswith("laser")]
        for k, name in enumerate(layout.names):
            if k < layout.n_action:
                entity = f"command/{name}"
            elif k in laser:
                continue
            else:
                entity = f"observation/{name}"
            rr.send_columns(entity, indexes=indexes, columns=rr.Scalars.columns(scalars=ev[:, k]), recording=rec)
        if laser:
            beams = ev[:, laser]
            rr.send_columns("laser/nearest", indexes=indexes, columns=rr.Scalars.columns(scalars=beams.min(axis=1)),
                            recording=rec)
            for k in range(n):  # one tensor per step: rerun's bar chart has no batched column form
                rec.set_time("tick", sequence=int(ticks[k]))
                rec.set_time("sim_time", duration=float(times[k]))
                rec.set_time("frame", sequence=k)
                rec.log("laser/beams", rr.BarChart(beams[k]))
        tick0 += n
        t0 = float(times[-1]) + 1.0 / demo.rate


def _describe(i: int, demo: Any, tick0: int) -> str:
    text = (f"episode {i}: {demo.label}, {len(demo)} steps at {demo.rate:g} Hz ({demo.duration:.1f} s) "
            f"from tick {tick0}")
    where = [f"in {demo.world}" if demo.world else "", f"from {demo.start}" if demo.start else "",
             f"seed {demo.seed}" + (f" spawn key {list(demo.spawn_key)}" if demo.spawn_key else "")
             if demo.seed is not None else ""]
    where = [w for w in where if w]
    return text + (f"; {', '.join(where)}" if where else "")


def map_world(demos: Sequence[Any], world: str | os.PathLike | None = None) -> Any:
    """The world description to draw under the paths: ``world`` (a built-in world's name
    or a world description ``.json`` file), else the built-in world the demonstrations
    name, else ``None`` (paths without a map)."""
    from hpsl.worlds import WorldDescription, builtin

    worlds = {"apartment": builtin.apartment, "corridor": builtin.corridor, "room": builtin.room}
    if world is not None:
        if str(world) in worlds:
            return worlds[str(world)]()
        return WorldDescription.load(world)
    names = {d.world for d in demos if d.world is not None}
    if len(names) == 1 and next(iter(names)) in worlds:
        return worlds[next(iter(names))]()
    return None


def view_demonstrations(path: str | os.PathLike, *, save: str | os.PathLike | None = None,
                        spawn: bool = False, recording_id: str | None = None,
                        world: str | os.PathLike | None = None) -> Path | None:
    """Open the demonstrations saved at ``path`` in rerun: a viewer (``spawn``) or an ``.rrd`` (``save``).

    Returns the ``.rrd`` written, or ``None`` when streaming to a viewer. Bad files raise
    the errors of :func:`hpsl.demos.load_demonstrations`; give exactly one of the targets.
    ``world`` is the map to draw the paths on (see :func:`map_world`).
    """
    from hpsl.demos import load_demonstrations

    if (save is None) == (not spawn):
        raise ValueError("give exactly one of save= or spawn=True")
    demos = load_demonstrations(path)  # before anything is written or started
    if not demos:
        raise ValueError(f"{path}: the file holds no demonstrations")
    description = map_world(demos, world)
    rr = _rerun()
    rec = rr.RecordingStream("hpsl", recording_id=recording_id)
    out = None
    if save is not None:
        out = Path(save)
        out.parent.mkdir(parents=True, exist_ok=True)
        rec.save(out)
    else:
        rec.spawn()
    rec.send_recording_name(Path(path).name)
    laser = any(n.startswith("laser") for d in demos for n in d.layout.names)
    other = any(k >= d.layout.n_action and not n.startswith("laser")
                for d in demos for k, n in enumerate(d.layout.names))
    posed = any(d.poses is not None for d in demos)
    rec.send_blueprint(demonstrations_blueprint(laser, other, posed), make_active=True, make_default=True)
    _log_demonstrations(rec, demos, description)
    rec.flush()
    if out is not None:
        rec.disconnect()
    return out


# ------------------------------------------------------------------------- ``hpsl view``
def configure_parser(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the ``hpsl view`` options to ``parser``."""
    parser.description = ("Open saved demonstrations in rerun: one recording per file, the episodes "
                          "one after another on the tick timeline (frame: the step within an episode), "
                          "with their labels, step labels, commands and laser, and each episode's path on the "
                          "map where the demonstrations recorded poses.")
    parser.add_argument("demonstrations", type=Path, help="a demonstrations .npz (hpsl teleop --out, "
                        "hpsl apartment --out, hpsl.demos.save_demonstrations)")
    parser.add_argument("--world", default=None, metavar="NAME|FILE.json",
                        help="the map to draw the paths on: apartment, corridor, room or a world description "
                             ".json (default: the built-in world the demonstrations were recorded in)")
    parser.add_argument("--rerun", nargs="+", default=["spawn"], metavar="TARGET",
                        help="spawn (a viewer; needs a display), FILE.rrd or save FILE.rrd (write the "
                             "recording there) (default: spawn)")
    return parser


def _target(words: list[str]) -> str:
    if len(words) == 2 and words[0] == "save":
        words = words[1:]
    if len(words) != 1 or words[0] == "save":
        raise ValueError(f"--rerun takes spawn, FILE.rrd or save FILE.rrd, got {' '.join(words)!r}")
    return words[0]


def run(args: argparse.Namespace) -> int:
    """Run ``hpsl view``; return the exit status (bad input raises, for the command's one error line)."""
    from hpsl.cli import _writable_file

    target = _target(list(args.rerun))
    if not Path(args.demonstrations).is_file():
        raise FileNotFoundError(2, "No such file", str(args.demonstrations))
    if target == "spawn":
        if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            raise ValueError("--rerun spawn needs a display for the viewer and none is set (DISPLAY, "
                             "WAYLAND_DISPLAY); write a file instead, e.g. --rerun save demos.rrd")
        view_demonstrations(args.demonstrations, spawn=True, world=args.world)
        logging.getLogger("hpsl").info(f"{args.demonstrations}: sent to the rerun viewer")
        return 0
    if Path(target).suffix != ".rrd":
        raise ValueError(f"--rerun {target}: name an .rrd file (or spawn)")
    _writable_file(target, "--rerun")
    out = view_demonstrations(args.demonstrations, save=target, world=args.world)
    logging.getLogger("hpsl").info(f"{args.demonstrations}: wrote {out} (open it with: rerun {out})")
    return 0
