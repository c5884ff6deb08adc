"""g(v) = k v^2 / 2: the power law at mu = 2, whose slope k v is linear."""

from fcomp.model.observer_g._spec import GFunction


def value(v, k, alpha, mu):
    """k v^2 / 2 [m/s^2]."""
    return 0.5 * k * v * v


def slope(v, k, alpha, mu):
    """k v [1/s]."""
    return k * v


G = GFunction("quadratic", 2, (), "k v^2 / 2", value, slope)
