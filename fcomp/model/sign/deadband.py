"""sgn(v_hat) with a dead band: 0 while |v_hat| <= eps. A v_hat that no sensor resolves from
0 gives no compensation, instead of the full compensation with a sign a transient of
1e-12 m/s decides (docs/model.md, "The sign at 0")."""

from fcomp.model.sign._spec import Sign, three_valued


def value(v, eps):
    """+1 above the band, -1 below it, 0 inside (its edges included)."""
    return three_valued(v, eps)


def band(eps):
    """The band's half-width is observer.sign_eps."""
    return eps


S = Sign("deadband", 1, ("sign_eps",), "0 while |v_hat| <= sign_eps, else sgn(v_hat)", value,
         band)
