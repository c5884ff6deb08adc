"""Every cell of Tables 2-3 outside the check's tolerance, with its likely cause.

Reads the results under DIR (default results/, swept with --check-conditioning), reruns
the observer runs to see whether a_hat reached a bound of the projection (observer.a_max)
after t = T_d, reads the step differences the results hold to see which cells the step
still moves by more than the tolerance, lists the cells with no single value apart, and
prints a
markdown section for docs/reproduction.md: a legend of causes, the count per cause, and
one line per cell outside tolerance. The causes are assigned by the rules in `causes()`
from the evidence in docs/reproduction.md; they are a diagnosis, not a measurement.

    python scripts/reproduction_cells.py [DIR] > docs/reproduction-cells.md
"""
from __future__ import annotations

import sys
from collections import Counter
from pathlib import Path

import numpy as np

from fcomp.experiment import config
from fcomp.model.paper import TOLERANCE
from fcomp.report.reproduce import paper_cells
from fcomp.sim.simulate import simulate

ROOT = Path(__file__).resolve().parents[1]

LEGEND = {
    "B": "rest point without full compensation: our mass stops where eqs. (56), (62) put it, "
         "1 - a_c (1/Kv + T_d)(1/Kp + 1/Kv + T_d); the paper's error is 0.6-0.8x ours "
         "(Fig. 8 too), so the final value and the 10-90 % and band levels differ",
    "C": "the paper's frictionless row depends on T_d; a Smith predictor with an exact model "
         "makes x(t) independent of T_d (proved in tests/test_core.py)",
    "D": "projection transient: a_hat reached a bound of [0, a_max] after the unfiltered step "
         "(eq. 32 kicks it at t = T_d); the printed law has no projection and diverges here, "
         "so this transient is ours, not the paper's",
    "E": "slow tail in the paper (settling > 3 s printed, ours less than half of it): the "
         "paper's estimate creeps in over tens of seconds, ours converges or is held at a "
         "bound sooner",
    "F": "final value of an observer row: ours ends nearer 1 than printed (the estimate "
         "reached a_c or the bound and the mass the reference)",
    "G": "final value of an observer row: ours stops short of the printed value (the mass "
         "sticks before a_hat converges; at rest G(v) = 0 freezes e, eq. (6))",
    "S": "step-sensitive: at half the step the cell moves by more than the tolerance, so "
         "the number is not fixed by the model to the comparison's precision (with the "
         "event-located method of the committed configs, only cells that have no single "
         "value either, below)",
    "H": "rise or settling time of an observer row whose estimate never touched a bound "
         "(in these tables the exact-velocity rows): the transient differs from the paper's "
         "without one identified cause",
}
OBSERVER_FREE = {"no_friction", "no_compensation"}


def bound_hits(name: str) -> dict[tuple, bool]:
    """(case, k, T_d) -> whether a_hat reached 0 or a_max after t = T_d."""
    exp = config.load(ROOT / "configs" / f"{name}.toml")
    hits = {}
    for run in exp.runs:
        case = run.labels.get("case")
        if case in OBSERVER_FREE or run.params.observer.a_max is None:
            continue
        r = simulate(run.params)
        p = run.params
        a = r["a_hat"][r.t > p.measurement.delay + 1e-9]  # a_hat(0) = 0 is no hit
        hit = bool(np.any(a <= 1e-9) or np.any(a >= p.observer.a_max - 1e-9))
        hits[case, float(p.observer.k), round(float(p.measurement.delay), 6)] = hit
    return hits


def step_spread(root: Path, name: str) -> dict[tuple, dict[str, float]]:
    """(case, k, T_d) -> |metric(h) - metric(h/2)|, from the step differences the committed
    results hold (they are swept with --check-conditioning, whose runs include h/2)."""
    from fcomp.sweep import store
    from fcomp.experiment.stepcheck import SUFFIX

    df, _ = store.read_table(root / name / "metrics.parquet")
    out = {}
    for _, r in df.iterrows():
        out[r["case"], float(r["observer.k"]), round(float(r["measurement.delay"]), 6)] = {
            m: abs(float(r[m + SUFFIX])) for m in TOLERANCE}
    return out


def causes(rec, hit: bool, spread: dict[str, float] | None) -> list[str]:
    d = None if spread is None else spread[rec.metric]
    ours_nan = isinstance(rec.ours, float) and np.isnan(rec.ours)
    if d is not None and not d <= TOLERANCE[rec.metric] and not (np.isnan(d) and ours_nan):
        first = ["S"]  # NaN against a number counts: the step decides whether it settles
    else:
        first = []
    return first + _model_causes(rec, hit)


def _model_causes(rec, hit: bool) -> list[str]:
    case, m = rec.case, rec.metric
    if case == "no_friction":
        return ["C"]
    if case == "no_compensation":
        return ["B"]
    out = []
    if m == "settling_time" and rec.paper > 3 and rec.ours < rec.paper / 2:
        out.append("E")
    if m == "steady_state":
        out.append("F" if abs(rec.ours - 1) < abs(rec.paper - 1) else "G")
    if hit:
        out.append("D")
    elif m != "steady_state" and not out:
        out.append("H")
    return out


def main(root: Path) -> None:
    cells = paper_cells(root)
    print("# Cells outside tolerance and their likely causes\n")
    print("Written by `python scripts/reproduction_cells.py` from the committed results/; "
          "see docs/reproduction.md for the evidence behind each cause. Tolerance: 0.05 s on "
          "rise and settling times, 0.01 on steady-state values.\n")
    print("| cause | meaning |\n|---|---|")
    for k, v in LEGEND.items():
        print(f"| {k} | {v} |")
    for name, c in cells.items():
        hits = bound_hits(name)
        spreads = step_spread(root, name)
        lines, count = [], Counter()
        ill = c[c["conditioned"] == False]  # noqa: E712 (None: not checked)
        single = c[c["conditioned"] != False]  # noqa: E712
        for rec in single[~single["within"]].rename(columns={"observer.k": "k"}).itertuples():
            key = (rec.case, float(rec.k), round(float(rec.column), 6))
            cs = causes(rec, hits.get(key, False), spreads.get(key))
            count.update(cs)
            ours = "n/a" if np.isnan(rec.ours) else f"{rec.ours:.3f}"
            lines.append(f"| {rec.row} | {rec.column:g} | {rec.metric} | {ours} | "
                         f"{rec.paper:.2f} | {rec.diff:+.2f} | {' '.join(cs)} |")
        print(f"\n## {name}: {len(lines)} of {len(single)} cells with one value outside\n")
        print("Cells per cause (a cell may have several): "
              + ", ".join(f"{k} {count[k]}" for k in sorted(count)) + "\n")
        print("| row | T_d | metric | ours | paper | diff | causes |\n|---|---|---|---|---|---|---|")
        print("\n".join(lines))
        print(f"\n### {name}: {len(ill)} cells with no single value\n")
        print("No number to compare: under the conditioning check (docs/conditioning.md) a "
              "perturbation far below any sensor's resolution moves them by more than 0.01 s "
              "/ 0.001. Our range, and whether the paper's value lies in it (widened by the "
              "tolerance):\n")
        print("| row | T_d | metric | our range | paper | paper in range |\n|---|---|---|---|---|---|")
        for rec in ill.itertuples():
            print(f"| {rec.row} | {rec.column:g} | {rec.metric} | {rec.low:.3f}-{rec.high:.3f} "
                  f"| {rec.paper:.2f} | {'yes' if rec.in_range else 'no'} |")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "results")
