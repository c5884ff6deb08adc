"""The LuGre model, eqs. (68)-(70) (C. Canudas de Wit, H. Olsson, K. J. Astrom and
P. Lischinsky, "A new model for control of systems with friction", IEEE Trans. Autom.
Control 40(3), 1995), the friction of the paper's Table 3:

    dz/dt = v - sigma0 |v| z / h(v)                      (68)
    F = sigma0 z + sigma1 dz/dt + Fv v                   (69)
    h(v) = Fc + (Fs - Fc) exp(-(v / v_s)^2)              (70)

and its steady state at constant velocity, eq. (71). The mass sticks through the bristle
state z, not through a mode.
"""

import math

import numpy as np
from pydantic import Field

from fcomp.model.friction._spec import FrictionModel


def stribeck(v, Fc, Fs, v_s):
    """h(v) = Fc + (Fs - Fc) exp(-(v/v_s)^2), eq. (70) [N]."""
    r = v / v_s
    q = r * r
    # exp(-q) is exactly 0.0 beyond q = 746; skipping the call there returns the same bits
    # and avoids libm's slow underflow path (which also sets errno)
    e = 0.0 if q > 746.0 else math.exp(-q)
    return Fc + (Fs - Fc) * e


def level(p, v, Fc):
    """h(v) of eq. (68), the Stribeck curve of eq. (70) [N]."""
    return stribeck(v, Fc, p.friction_Fs, p.friction_v_s)


def zdot(v, z, Fc, Fs, v_s, sigma0):
    """dz/dt = v - sigma0 |v| / h(v) z, eq. (68) [m/s]."""
    return v - sigma0 * abs(v) / stribeck(v, Fc, Fs, v_s) * z


def force(p, Fc, v, u, z):
    """(F [N], dz/dt [m/s]) of eqs. (68)-(69)."""
    dz = zdot(v, z, Fc, p.friction_Fs, p.friction_v_s, p.friction_sigma0)
    return p.friction_sigma0 * z + p.friction_sigma1 * dz + p.friction_Fv * v, dz


def steady_force(v, Fc, Fs, v_s, Fv):
    """Steady-state force at constant velocity (dz/dt = 0), eq. (71) [N]; numpy, not
    compiled."""
    v = np.asarray(v, dtype=float)
    return (Fc + (Fs - Fc) * np.exp(-((v / v_s) ** 2))) * np.sign(v) + Fv * v


MODEL = FrictionModel(
    "lugre", 3, uses=("Fc", "Fs", "Fv", "v_s", "sigma0", "sigma1"), static=None,
    force=force, level=level,
    fields={
        "v_s": Field(0.001, gt=0, allow_inf_nan=False, description="Stribeck velocity [m/s]"),
        "sigma0": Field(1e5, gt=0, allow_inf_nan=False, description="bristle stiffness [N/m]"),
        "sigma1": Field(math.sqrt(1e5), ge=0, allow_inf_nan=False,
                        description="bristle damping [Ns/m]"),
    })
