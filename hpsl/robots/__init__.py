"""Robot descriptions: what an event means, the environment interface, the two robots.

Nothing here imports dartpy; the DART body of a robot is built in
:mod:`hpsl.robots.dart`.
"""

from hpsl.robots.base import Environment, EventLayout, RangeRobot, beam_ray_angles
from hpsl.robots.khepera import KHEPERA_ACTIONS, KheperaLike
from hpsl.robots.kompai import KompaiLike

__all__ = ["Environment", "EventLayout", "KHEPERA_ACTIONS", "KheperaLike", "KompaiLike",
           "RangeRobot", "beam_ray_angles"]
