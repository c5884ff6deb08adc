"""g(v) = k ln(cosh(alpha v)), the observer function of the paper's Table 1 runs."""

import math

from fcomp.model.observer_g._spec import GFunction

_LN2 = math.log(2.0)


def value(v, k, alpha, mu):
    """k ln(cosh(alpha v)) [m/s^2], as ln cosh(a) = |a| + ln(1 + exp(-2|a|)) - ln 2, which
    does not overflow where cosh does (|a| > 710)."""
    a = abs(alpha * v)
    return k * (a + math.log1p(math.exp(-2.0 * a)) - _LN2)


def slope(v, k, alpha, mu):
    """k alpha tanh(alpha v) [1/s]."""
    return k * alpha * math.tanh(alpha * v)


G = GFunction("lncosh", 0, ("alpha",), "k ln(cosh(alpha v)), Table 1", value, slope)
