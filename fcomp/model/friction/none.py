"""No friction: a mass on an ideal bearing, F = 0."""

from fcomp.model.friction._spec import FrictionModel


def force(p, Fc, v, u, z):
    """F = 0 [N], no bristle state."""
    return 0.0, 0.0


MODEL = FrictionModel("none", 0, uses=(), static=None, force=force)
