"""A step of the amplitude at reference.start: the paper's Tables 2 and 3."""

import math

from fcomp.model.reference._spec import ReferenceSignal


def signal(t, amplitude, start, period, frequency):
    """amplitude from start on, 0 before."""
    return amplitude if t >= start else 0.0


def edge(t, start, period):
    """The step's instant, while it is ahead."""
    return start if start > t else math.inf


R = ReferenceSignal("step", 0, ("start",), "a step of the amplitude at start", signal, edge,
                    held=True)
