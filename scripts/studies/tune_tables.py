"""Tuned predictor filter N for the predictor cells of Tables 2 and 3 (docs/studies.md).

For every cell of configs/table2.toml and table3.toml with a filtered predictor (euler,
pade1, heun, pade2; 24 cells a table), fcomp.studies.tune searches N in [0.1, 1000] (log10, 9-point
grid, then the bounded refinement) for

- the smallest 1 % settling time (the tables' own metric conventions),
- the smallest IAE, the integral of |r - x| over the 40 s (a smooth measure of the
  position tracking error), and
- the stability margin: the largest N at which the run ends ok and settles (bisection),

once with the configs as committed (the projection of a_hat onto [0, Fs/M]) and once for
the adaptive law as printed (observer.a_max removed). Everything else is the config's: its
solver method and step, horizon, gains, the N footnotes as the config's own values.

    python scripts/studies/tune_tables.py [--out results/studies] [--jobs 2] [--report]

Writes OUT/tune/<variant>-<table>-<objective>.parquet (the tuned tables, fcomp.studies.tune's
tuned.parquet) and keeps every evaluation under OUT/tune/<variant>/<table>/runs/, so an
interrupted study resumes; prints the markdown tables of docs/studies.md. ``--report``
only prints them from the stored files.
"""

from __future__ import annotations

import argparse
import math
import shutil
import time
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd

from fcomp.experiment import config
from fcomp.sweep import store
from fcomp.studies.tune import STABLE, TuneSpec, select, tune

ROOT = Path(__file__).resolve().parents[2]
TABLES = ("table2", "table3")
VARIANTS = ("projection", "printed")  # a_hat projected onto [0, Fs/M], or the law as printed
OBJECTIVES = ("settling_time", "iae", STABLE)
PREDICTORS = ["euler", "pade1", "heun", "pade2"]
BOUNDS = (0.1, 1000.0)


def experiment(table: str, variant: str):
    """The table's config, only its predictor cells; ``printed`` drops the projection."""
    path = ROOT / "configs" / f"{table}.toml"
    text = path.read_text()
    raw = tomllib.loads(text)
    if variant == "printed":
        raw["base"].pop("observer.a_max")
        text += "\n# scripts/studies/tune_tables.py: observer.a_max removed (the law as printed)\n"
    exp = config.from_dict(raw, source=text, where=str(path.relative_to(ROOT)))
    return select(exp, {"case": PREDICTORS})


def result_path(out: Path, variant: str, table: str, objective: str) -> Path:
    return out / "tune" / f"{variant}-{table}-{objective}.parquet"


def run(out: Path, jobs: int) -> None:
    for variant in VARIANTS:
        for table in TABLES:
            exp = experiment(table, variant)
            for objective in OBJECTIVES:
                spec = TuneSpec("predictor.N", *BOUNDS, log=True, objective=objective)
                start = time.perf_counter()
                s = tune(exp, spec, out / "tune" / variant, jobs=jobs)
                shutil.copyfile(s.out / "tuned.parquet",
                                result_path(out, variant, table, objective))
                print(f"<!-- {variant} {table} {objective}: {s.evaluations} evaluations, "
                      f"{s.ran} simulated, {time.perf_counter() - start:.0f} s -->", flush=True)


def _num(v: float) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "—"
    return "inf" if math.isinf(v) else f"{v:.3g}"


def _key(df: pd.DataFrame):
    return df.set_index(["case", "observer.k", "measurement.delay"])


def load(out: Path, variant: str, table: str, objective: str) -> pd.DataFrame:
    df, _ = store.read_table(result_path(out, variant, table, objective))
    return df


def tuned_markdown(out: Path, variant: str, table: str) -> list[str]:
    """Per cell: tuned N for the settling time and the time there, then the config's N
    (the paper's footnote value) and the time at it; N tuned for the IAE; the stability
    margin in N."""
    best = _key(load(out, variant, table, "settling_time"))
    iae = _key(load(out, variant, table, "iae"))
    margin = _key(load(out, variant, table, STABLE))
    delays = sorted(best.index.get_level_values(2).unique())
    head = " | ".join(f"T_d = {d:g}" for d in delays)
    lines = [f"| Row | {head} |", "|---" * (len(delays) + 1) + "|"]
    for case in PREDICTORS:
        for k in sorted(best.index.get_level_values(1).unique()):
            cells = []
            for d in delays:
                b, m = best.loc[(case, k, d)], margin.loc[(case, k, d)]
                a = iae.loc[(case, k, d)]
                up = ("≥ 1000" if math.isnan(m["upper"]) and m["objective"] > 0.5
                      else "none" if math.isnan(m["value"]) else f"{m['value']:.3g}")
                cells.append(f"**{_num(b['value'])}**: {_num(b['objective'])} s "
                             f"({_num(b['config_value'])}: {_num(b['config_objective'])} s); "
                             f"IAE **{_num(a['value'])}**; max {up}")
            lines.append(f"| {case}, k={k:g} | " + " | ".join(cells) + " |")
    return lines


def claim_violations(df: pd.DataFrame, factor: float = 1.0,
                     along: tuple[str, ...] = ("k", "delay")) -> tuple[list[str], int]:
    """Pairs of cells against the paper's claim (section 4, on Table 3): a larger observer
    gain or a larger delay needs a lower filter N. A pair is the cell with the larger k
    (same predictor and T_d) or the larger T_d (same predictor and k) beside the other one;
    it violates the claim when its N is above ``factor`` times the other's (``along``: the
    pairs in k, in the delay, or both). A stability
    margin where no N in the bounds is stable counts as 0 (below any N). Returns the
    violations and the number of pairs tested: pairs with a cell without a value, or with
    both cells beyond the search (both stable up to the upper bound, or both stable
    nowhere), say nothing and are skipped."""
    out, tested = [], 0
    d = _key(df)
    for case in d.index.get_level_values(0).unique():
        part = d.loc[case]
        ks = sorted(part.index.get_level_values(0).unique())
        ds = sorted(part.index.get_level_values(1).unique())
        pairs = [((k1, t), (k2, t)) for t in ds for k1, k2 in zip(ks, ks[1:])] \
            if "k" in along else []
        pairs += [((k, t1), (k, t2)) for k in ks for t1, t2 in zip(ds, ds[1:])] \
            if "delay" in along else []
        for lo, hi in pairs:
            a, b = part.loc[lo], part.loc[hi]
            va, vb = _margin_value(a), _margin_value(b)
            if not (np.isfinite(va) and np.isfinite(vb)):
                continue
            if (_beyond(a) and _beyond(b)) or (va == 0 and vb == 0):
                continue
            tested += 1
            if vb > factor * va:
                out.append(f"{case}: N(k={hi[0]:g}, T_d={hi[1]:g}) = {_bound(b)} > "
                           f"N(k={lo[0]:g}, T_d={lo[1]:g}) = {_bound(a)}")
    return out, tested


def _margin_value(rec) -> float:
    """The cell's N; for a stability margin with no stable N in the bounds, 0."""
    if rec["objective_name"] == STABLE and np.isnan(rec["value"]) and rec["objective"] < 0.5:
        return 0.0
    return rec["value"]


def _beyond(rec) -> bool:
    """A stability margin at the upper bound: stable on the whole search interval."""
    return rec["objective_name"] == STABLE and rec["objective"] > 0.5 and np.isnan(rec["upper"])


def _bound(rec) -> str:
    if _margin_value(rec) == 0:
        return f"< {BOUNDS[0]:g} (none stable)"
    return f">= {rec['value']:.3g}" if _beyond(rec) else f"{rec['value']:.3g}"


def report(out: Path) -> None:
    for variant in VARIANTS:
        for table in TABLES:
            if not all(result_path(out, variant, table, o).is_file() for o in OBJECTIVES):
                continue
            lines = tuned_markdown(out, variant, table)
            print(f"\n### {table}, {variant}\n")
            print("\n".join(lines))
            best = load(out, variant, table, "settling_time")
            margin = load(out, variant, table, STABLE)
            better = best["objective"] < best["config_objective"] - 0.01
            print(f"\nTuned N settles at least 0.01 s sooner than the config's N in "
                  f"{int(better.sum())} of {len(best)} cells; the config's own run does not "
                  f"settle in {int(np.isinf(best['config_objective']).sum())}, the tuned one "
                  f"in {int(np.isinf(best['objective']).sum())}.")
            iae = load(out, variant, table, "iae")
            for name, df in (("N tuned for settling", best), ("N tuned for IAE", iae),
                             ("margin in N", margin)):
                v, tested = claim_violations(df)
                nk = [len(claim_violations(df, along=(a,))[0]) for a in ("k", "delay")]
                print(f"\nClaim 'lower N for larger k and T_d' on the {name}: "
                      f"{len(v)} of {tested} pairs tested violate it ({nk[0]} in k, "
                      f"{nk[1]} in T_d)" + (":" if v else "."))
                for line in v:
                    print(f"- {line}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "studies")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--report", action="store_true", help="only print the stored results")
    args = parser.parse_args()
    if not args.report:
        (args.out / "tune").mkdir(parents=True, exist_ok=True)
        run(args.out, args.jobs)
    report(args.out)


if __name__ == "__main__":
    main()
