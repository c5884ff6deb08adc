"""A ramp of slope amplitude [m/s] from reference.start: the ramp-tracking controller's
reference, eqs. (58)-(60), (64)-(66)."""

import math

from fcomp.model.reference._spec import ReferenceSignal


def signal(t, amplitude, start, period, frequency):
    """amplitude (t - start) from start on, 0 before."""
    return amplitude * (t - start) if t >= start else 0.0


def edge(t, start, period):
    """The corner at start, while it is ahead."""
    return start if start > t else math.inf


R = ReferenceSignal("ramp", 4, ("start",), "a ramp of slope amplitude from start", signal,
                    edge)
