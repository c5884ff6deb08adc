"""sgn(v_hat) with sgn(0) = 0, the law as printed in eqs. (32)-(35) (the paper's Simulink
sign block)."""

from fcomp.model.sign._spec import Sign, three_valued


def value(v, eps):
    """+1, -1, or 0 at v = 0 exactly."""
    return three_valued(v, 0.0)


def band(eps):
    """No dead band: v_hat's own zero crossings switch it."""
    return 0.0


S = Sign("sgn", 0, (), "sgn(v_hat), sgn(0) = 0 (the paper's Simulink sign block)", value, band)
