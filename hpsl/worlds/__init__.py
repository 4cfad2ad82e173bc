"""World descriptions (data), the pure-numpy fake world and the shipped worlds.

The DART builder lives in :mod:`hpsl.worlds.dart` and imports dartpy only when used.
"""

from hpsl.worlds.builtin import apartment, corridor, room
from hpsl.worlds.description import (Box, Region, StartPose, WorldDescription,
                                     WorldDescriptionError, wall)
from hpsl.worlds.fake import FakeWorld

__all__ = ["Box", "FakeWorld", "Region", "StartPose", "WorldDescription", "apartment", "corridor",
           "WorldDescriptionError", "room", "wall"]
