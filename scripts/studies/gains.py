"""Which gains and reference filter fit the frictionless row of Tables 2-3?

    python scripts/studies/gains.py

The "No friction exists" row is linear, and with an exact Smith model its response x(t) is
the delay-free step response of eq. (63), K_p K_v / ((s + K_p)(s + K_v)), times H_p(s) of
eq. (67) when the reference filter is in the path, whatever T_d is (tests/test_core.py).
This prints its 10-90 % rise time and 1 %, 2 % and 5 % settling times (fcomp.sim.metrics
conventions) for Table 1's gain pairs and a scan of others, against the printed 0.57 s and
1.18 s (docs/reproduction.md, decisions 1-3).
"""

from __future__ import annotations

import itertools

import numpy as np
from scipy import signal

from fcomp.sim.metrics import rise_time, settling_time

T = np.linspace(0.0, 30.0, 300001)


def response(Kp: float, Kv: float, w_pc: float | None) -> np.ndarray:
    den = np.polymul([1.0, Kp], [1.0, Kv])
    if w_pc is not None:
        den = np.polymul(den, [1.0 / w_pc, 1.0])
    return signal.step((Kp * Kv, den), T=T)[1]


def row(Kp: float, Kv: float, w_pc: float | None) -> tuple[float, ...]:
    y = response(Kp, Kv, w_pc)
    return (rise_time(T, y, 1.0),) + tuple(settling_time(T, y, 1.0, b) for b in (0.01, 0.02, 0.05))


def main() -> None:
    print("paper: rise 0.57 s, settling 1.18 s")
    print("| K_p | K_v | filter w_pc | rise | settle 1 % | settle 2 % | settle 5 % |")
    print("|---|---|---|---|---|---|---|")
    for Kp, Kv in ((4, 20), (5, 15), (4, 15), (5, 20)):
        for w in (None, 3.0):
            r, s1, s2, s5 = row(Kp, Kv, w)
            print(f"| {Kp} | {Kv} | {w or '-'} | {r:.3f} | {s1:.3f} | {s2:.3f} | {s5:.3f} |")
    best = []
    for Kp, Kv in itertools.product(np.arange(2.0, 10.01, 0.5), np.arange(2.0, 40.01, 1.0)):
        if abs(Kp - Kv) > 0.1:
            r, s1, s2, s5 = row(Kp, Kv, None)
            for band, s in ((0.01, s1), (0.02, s2), (0.05, s5)):
                best.append((abs(r - 0.57) + abs(s - 1.18), Kp, Kv, band, r, s))
    print("\nclosest pairs without the filter (|rise - 0.57| + |settle - 1.18|):")
    for err, Kp, Kv, band, r, s in sorted(best)[:8]:
        print(f"  K_p {Kp:.1f}, K_v {Kv:.0f}, band {band:.0%}: rise {r:.3f}, settle {s:.3f} "
              f"(off by {err:.3f})")


if __name__ == "__main__":
    main()
