"""tanh(v_hat / eps): a smooth sign, which tends to sgn(v_hat) as eps -> 0; rk4_events
integrates it with no mode and no event."""

import math

from fcomp.model.sign._spec import Sign


def value(v, eps):
    """tanh(v / eps) [-]."""
    return math.tanh(v / eps)


S = Sign("tanh", 2, ("sign_eps",), "tanh(v_hat / sign_eps)", value, None)
