"""g(v) = k |v|: its slope is k sgn(v), and Lemma 1 gives the estimation error
e(t) = e(0) exp(-k t) while the mass slides."""

from fcomp.model.observer_g._spec import GFunction


def value(v, k, alpha, mu):
    """k |v| [m/s^2]."""
    return k * abs(v)


def slope(v, k, alpha, mu):
    """k sgn(v) [1/s], 0 at v = 0."""
    if v > 0.0:
        return k
    if v < 0.0:
        return -k
    return 0.0


G = GFunction("abs", 3, (), "k |v|; Lemma 1 gives e(t) = e(0) exp(-k t)", value, slope)
