"""The dissertation's experiments as commands, and the stacks they run."""

from hpsl.experiments.stacks import PRESETS, apartment_stack

__all__ = ["PRESETS", "apartment_stack"]
