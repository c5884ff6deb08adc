"""A coarse trace of one run: the loop's signals at a few instants, with its metrics.

    python scripts/studies/trace.py [CONFIG] [--set key=value ...] [--times 0.1,0.2,...]

CONFIG (optional) supplies its [base]; --set overrides it (as in ``fcomp run``). Used for
docs/reproduction.md, decision 6: without the projection, the kick of a_hat at t = T_d.
"""

from __future__ import annotations

import argparse

import numpy as np

from fcomp import simulate
from fcomp.experiment import config
from fcomp.sim.metrics import result_metrics
from fcomp.experiment.overrides import parse_sets

TIMES = (0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0, 1.5, 2, 3, 5, 10, 20, 39.9)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config", nargs="?")
    ap.add_argument("--set", dest="sets", action="append", default=[])
    ap.add_argument("--times", default=",".join(map(str, TIMES)))
    a = ap.parse_args()
    params, conventions = config.single(a.config, parse_sets(a.sets))
    r = simulate(params)
    m = result_metrics(r, conventions)
    print(f"{r.status}: rise {m['rise_time']:.3f} s, settling {m['settling_time']:.3f} s, "
          f"steady state {m['steady_state']:.4f}")
    for tt in (float(s) for s in a.times.split(",")):
        j = int(np.searchsorted(r.t, tt))
        if j >= len(r.t):
            break
        print(f"t={r.t[j]:6.3f} x={r['x'][j]:.4f} x_o={r['x_o'][j]:.4f} v={r['v'][j]:+.4f} "
              f"v_hat={r['v_hat'][j]:+.4f} u={r['u'][j]:+.3f} F={r['F'][j]:+.3f} "
              f"a_hat={r['a_hat'][j]:+.4f}")


if __name__ == "__main__":
    main()
