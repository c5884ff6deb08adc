"""A sine of the amplitude at reference.frequency."""

import math

from fcomp.model.reference._spec import ReferenceSignal


def signal(t, amplitude, start, period, frequency):
    """amplitude sin(2 pi f t)."""
    return amplitude * math.sin(2.0 * math.pi * frequency * t)


def edge(t, start, period):
    """None: the sine is smooth."""
    return math.inf


R = ReferenceSignal("sine", 3, ("frequency",), "a sine", signal, edge)
