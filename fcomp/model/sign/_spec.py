"""What a sign of the compensation declares.

A sign is one module of this package that defines ``S``, a :class:`Sign`. Its laws are
plain Python functions of floats, so that this package imports neither numba nor the
simulation; fcomp.sim.blocks.observer compiles them into the kernels. A law may call only
``abs``, ``min``, ``max`` and ``math``; the ``value`` of a sign that declares a band is
:func:`three_valued` at it (the kernels compile that function, not the module's value).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable


@dataclass(frozen=True)
class Sign:
    """The sign s(v_hat) that multiplies the estimate in the compensation
    u = u_c + M a_hat s and in the rate of eq. (32), declared once, in its own module.

    - ``value(v, eps) -> s`` [-], of v = v_hat [m/s] and eps = observer.sign_eps [m/s],
      whether it reads eps or not;
    - ``band(eps)`` [m/s], for a sign that takes only -1, 0 and +1: the half-width of its
      dead band (0 while |v| <= band, sgn(v) outside; 0 for the printed sgn). rk4_events
      makes such a sign a mode and locates where v_hat enters or leaves the band
      (docs/model.md, "Event location"). Its value is then :func:`three_valued` at that
      band, which is what the kernels compile for it. ``None`` for a smooth sign, which
      rk4_events integrates as it is, with no mode and no event; the kernels compile its
      ``value``.
    """

    name: str  # the config's observer.sign, and the module's name
    code: int  # the kernel's integer code; never reused, never renumbered
    uses: tuple[str, ...]  # observer.* parameters it reads
    law: str  # what it computes
    value: Callable
    band: Callable | None


def three_valued(v: float, band: float) -> float:
    """The law of every sign of three values: +1 above the dead band, -1 below it, 0
    inside (its edges included); 0 * band is that 0 for a band >= 0 and NaN for a NaN
    band, so that a sign code no module declares (band NaN) makes its run diverge."""
    if v > band:
        return 1.0
    if v < -band:
        return -1.0
    return 0.0 * band
