"""Streaming runs to rerun (the only part of hpsl that imports rerun, and only when used)."""

from hpsl.viz.rerun_sink import RerunSink, default_blueprint

__all__ = ["RerunSink", "default_blueprint"]
