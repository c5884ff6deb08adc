"""What a reference signal declares, and the one helper its laws may share with the others.

A reference signal is one module of this package that defines ``R``, a
:class:`ReferenceSignal`. Its laws are plain Python functions of floats, so that this
package imports neither numba nor the simulation; fcomp.sim.blocks.reference compiles them
into the kernels, with :func:`periodic_edge`. A law may call only that helper, ``abs``,
``min``, ``max`` and ``math``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable


def periodic_edge(t, offset, half):
    """The first instant after t of the grid offset + k half (k an integer): the edges of
    a wave that switches every half period."""
    k = math.floor((t - offset) / half) + 1.0
    edge = offset + k * half
    while edge <= t:  # the division rounded k down once too often
        k += 1.0
        edge = offset + k * half
    return edge


@dataclass(frozen=True)
class ReferenceSignal:
    """One reference r(t) [m] entering the reference filter H_p(s), eq. (67), declared
    once, in its own module. Its laws take the reference.* parameters, whether they read
    them or not:

    - ``signal(t, amplitude, start, period, frequency) -> r(t)``;
    - ``edge(t, start, period)``: the first instant after t at which r(t) or its slope
      jumps (``math.inf`` if none), where the event-located method ends a segment.

    ``held``: r is read at the major step and held over its RK4 stages, as Simulink's Step
    block does in a fixed-step run, so that a jump at t_s acts exactly at t_s (the
    references that jump)."""

    name: str  # the config's reference.kind, and the module's name
    code: int  # the kernel's integer code; never reused, never renumbered
    uses: tuple[str, ...]  # reference.* parameters it reads besides the amplitude
    law: str  # what it computes
    signal: Callable
    edge: Callable
    held: bool = False
