"""One fixed colour per behavior, shared by every rerun view of a recording.

Contexts (behaviors) take the colours of :data:`PALETTE` (Tableau 10) in the order a
recording first meets their names, so a behavior has the same colour in the λ and
match plots, in the state lanes and on the map; a recording's order is the stack's
context order, and the teacher's demonstrations come in that order too (ToTV, Wake,
ToKitchen, Serve). Names that are not behaviors have fixed neutral colours.
"""

from __future__ import annotations

from typing import Iterable

__all__ = ["PALETTE", "UNDECIDED_COLOR", "BehaviorColors", "module_color"]

RGB = tuple[int, int, int]

#: The colours of the first ten behaviors (Tableau 10); the eleventh takes the first again.
PALETTE: tuple[RGB, ...] = ((31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
                            (140, 86, 75), (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207))
#: The state lane of a context layer while no context dominates (``"undecided"``), and the
#: lanes of what is not a behavior (an episode without step labels).
UNDECIDED_COLOR: RGB = (70, 70, 70)
#: The driving lane: the reactive fallback in grey, a learned module in a light neutral tone.
FALLBACK_COLOR: RGB = (110, 110, 110)
MODULE_COLOR: RGB = (96, 150, 150)


class BehaviorColors:
    """Name → colour: each new name takes the next colour of :data:`PALETTE`, then keeps it."""

    def __init__(self, names: Iterable[str] = ()) -> None:
        self._colors: dict[str, RGB] = {}
        for name in names:
            self(name)

    def __call__(self, name: str) -> RGB:
        if name not in self._colors:
            self._colors[name] = PALETTE[len(self._colors) % len(PALETTE)]
        return self._colors[name]

    def __contains__(self, name: object) -> bool:
        return name in self._colors

    @property
    def names(self) -> tuple[str, ...]:
        """The names met so far, in order."""
        return tuple(self._colors)


def module_color(name: str) -> RGB:
    """The colour of a module in the "which module drives" lane."""
    return FALLBACK_COLOR if name == "fallback" else MODULE_COLOR
