"""A triangle wave of +-amplitude: 0 at t = 0 and rising, its peaks at P/4 and 3P/4."""

from fcomp.model.reference._spec import ReferenceSignal, periodic_edge


def signal(t, amplitude, start, period, frequency):
    """Slope 4 amplitude / period, rising from 0 at t = 0."""
    phase = (t / period + 0.25) % 1.0  # r(0) = 0, rising
    return amplitude * (4.0 * phase - 1.0 if phase < 0.5 else 3.0 - 4.0 * phase)


def edge(t, start, period):
    """Its corners, at P/4 + k P/2."""
    half = 0.5 * period
    return periodic_edge(t, 0.5 * half, half)


R = ReferenceSignal("triangle", 2, ("period",), "a triangle wave", signal, edge)
