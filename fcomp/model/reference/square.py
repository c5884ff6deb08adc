"""A square wave of +-amplitude, +amplitude on the first half of each period."""

from fcomp.model.reference._spec import ReferenceSignal, periodic_edge


def signal(t, amplitude, start, period, frequency):
    """+amplitude on the first half of each period from t = 0, -amplitude on the second."""
    phase = (t / period) % 1.0
    return amplitude if phase < 0.5 else -amplitude


def edge(t, start, period):
    """Its switches, every half period from t = 0."""
    return periodic_edge(t, 0.0, 0.5 * period)


R = ReferenceSignal("square", 1, ("period",), "a square wave", signal, edge, held=True)
