"""g(v) = k |v|^mu, Friedland and Park's observer function (B. Friedland and Y.-J. Park,
"On adaptive friction compensation", IEEE Trans. Autom. Control 37(10), 1992)."""

from fcomp.model.observer_g._spec import GFunction


def value(v, k, alpha, mu):
    """k |v|^mu [m/s^2]."""
    return k * abs(v) ** mu


def slope(v, k, alpha, mu):
    """k mu |v|^(mu - 1) sgn(v) [1/s]; 0 at v = 0."""
    if v == 0.0:
        return 0.0
    s = 1.0 if v > 0.0 else -1.0
    return k * mu * abs(v) ** (mu - 1.0) * s


G = GFunction("power", 1, ("mu",), "k |v|^mu, Friedland and Park (1992)", value, slope)
