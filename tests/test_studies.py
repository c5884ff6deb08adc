"""The paper's claim about the predictor filter, tested over our tuned values (issue 14).

Section 4 of the paper, on Table 3: "for a fixed k, it is required to apply filtering with
lower cut off frequencies to obtain similar position tracking errors when either observer
gain or dead time increases". scripts/studies/tune_tables.py tuned N per cell of Tables 2
and 3 and found each cell's stability margin in N; its results are committed under
results/studies/tune/ (docs/studies.md, sections 2-3). Those files are data: the claims
below hold or fail on them whatever the code does, so a sample of their cells is tuned
again here with today's code (the last test), and a change that moves the tuned numbers
fails there. Here the claim is checked on them:
a cell with a larger k or a larger T_d must not need a larger N. Where our numbers do not
support the claim the test is a strict xfail with the reason, so that a change that makes
it hold is noticed (as in tests/test_reproduction.py).
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pandas as pd
import pytest

from fcomp.studies.tune import TuneSpec, select, tune
from fcomp.sweep import store

ROOT = Path(__file__).resolve().parents[1]
STUDY = ROOT / "results" / "studies" / "tune"


def _script():
    spec = importlib.util.spec_from_file_location(
        "tune_tables", ROOT / "scripts" / "studies" / "tune_tables.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


tune_tables = _script()


def _cells(rows: list[tuple]) -> pd.DataFrame:
    return pd.DataFrame(rows, columns=["case", "observer.k", "measurement.delay", "value",
                                       "objective", "upper", "objective_name"])


def test_the_claim_check_finds_exactly_the_pairs_that_break_monotonicity():
    """On made-up cells: N falls with k and T_d except one step up in T_d at k = 1."""
    rows = [("p", 1, 0.1, 10.0, 1.0, 1.0, "iae"), ("p", 1, 0.2, 20.0, 1.0, 1.0, "iae"),
            ("p", 5, 0.1, 5.0, 1.0, 1.0, "iae"), ("p", 5, 0.2, 1.0, 1.0, 1.0, "iae")]
    violations, tested = tune_tables.claim_violations(_cells(rows))
    assert tested == 4 and violations == ["p: N(k=1, T_d=0.2) = 20 > N(k=1, T_d=0.1) = 10"]
    # margins beyond the search bound on both sides of a pair say nothing
    rows = [("p", 1, 0.1, 1000.0, 1.0, float("nan"), "stable"),
            ("p", 5, 0.1, 1000.0, 1.0, float("nan"), "stable")]
    assert tune_tables.claim_violations(_cells(rows)) == ([], 0)


def _study(variant: str, table: str, objective: str) -> pd.DataFrame:
    df, meta = store.read_table(STUDY / f"{variant}-{table}-{objective}.parquet")
    assert meta["tune"]["param"] == "predictor.N" and len(df) == 24
    return df


LABEL = {"settling_time": "settling time", "iae": "IAE"}
TUNED = "with the projection, N tuned for the {0} jumps by decades between neighbouring " \
    "cells, both ways: the {0} is nearly flat in N over decades, or has several minima " \
    "(docs/studies.md, section 3)"
PRINTED = "for the law as printed, N tuned for the {0} sits just below the stability " \
    "margin, which at k = 1 rises from T_d = 0.2 to 0.3; at T_d = 0.1, where N up to the " \
    "margin is stable, some predictors do best at a larger N with the larger gain " \
    "(docs/studies.md, section 3)"
CASES = [
    # (variant, table, objective, along, reason if our numbers do not support the claim)
    *[(v, t, o, ("k", "delay"), (TUNED if v == "projection" else PRINTED).format(LABEL[o]))
      for v in ("projection", "printed") for t in ("table2", "table3")
      for o in ("settling_time", "iae")],
    # the law as printed: no N works at the larger gain once T_d >= 0.2, and the margin
    # falls with k in every pair; in T_d it falls from 0.1 to 0.2 but rises again to 0.3
    ("printed", "table2", "stable", ("k",), None),
    ("printed", "table3", "stable", ("k",), None),
    ("printed", "table2", "stable", ("delay",), "the margin at k = 1 rises from T_d = 0.2 "
     "to 0.3 for every predictor (0.29-0.44 to 0.51-0.97; docs/studies.md, section 4)"),
    ("printed", "table3", "stable", ("delay",), "the margin at k = 1 rises from T_d = 0.2 "
     "to 0.3 for every predictor (0.44-0.67 to 0.66-1.3; docs/studies.md, section 4)"),
    # with the projection the margins are where the event-located method stops because the
    # projection's switches accumulate (status chattering), high in N and not ordered
    ("projection", "table2", "stable", ("k", "delay"), "with the projection the margin is "
     "where the projection's switches accumulate (N 379-991 in 11 cells, >= 1000 in the "
     "others) and is higher at the larger gain or delay in 5 of 17 pairs (Euler's from "
     "T_d = 0.1 to 0.2, Heun's and the 2nd-order Pade inverse at T_d = 0.2; "
     "docs/studies.md, section 4)"),
    ("projection", "table3", "stable", ("k", "delay"), "with the projection the margin is "
     "where the projection's switches accumulate (N 730-939 in 5 cells, >= 1000 in the "
     "others) and is higher at the larger gain or delay in 3 of 10 pairs (Heun's and the "
     "2nd-order Pade inverse at T_d = 0.2; docs/studies.md, section 4)"),
]


@pytest.mark.parametrize("variant, table, objective, along", [
    pytest.param(v, t, o, a, marks=pytest.mark.xfail(strict=True, reason=why) if why else (),
                 id=f"{v}-{t}-{o}-{'+'.join(a)}")
    for v, t, o, a, why in CASES])
def test_larger_gain_or_delay_needs_no_larger_filter_N(variant, table, objective, along):
    violations, tested = tune_tables.claim_violations(_study(variant, table, objective),
                                                      along=along)
    assert tested >= 8, "too few cells with a value to test the claim"
    assert not violations, "\n".join(violations)


@pytest.mark.xfail(strict=True, reason="under rk4_events the projection's switches "
                   "accumulate (status chattering) above N = 379-991 in 11 cells of Table 2 "
                   "and 730-939 in 5 cells of Table 3; no run diverges (docs/studies.md, "
                   "section 4)")
def test_with_the_projection_every_N_up_to_1000_is_stable():
    """The projection bounds the estimate: no predictor cell of either table diverges or
    fails to settle for N in [0.1, 1000], so the margins there say nothing about the claim
    (docs/studies.md, section 3)."""
    for table in ("table2", "table3"):
        df = _study("projection", table, "stable")
        assert (df["value"] == 1000.0).all() and df["upper"].isna().all()


def test_with_the_projection_the_margin_is_far_above_the_papers_N():
    """With the projection the margin in N (the top of the highest stable interval) lies
    above 300 in every predictor cell of both tables, three times the paper's N = 100 and
    more above its footnotes (docs/studies.md, section 4)."""
    for table in ("table2", "table3"):
        df = _study("projection", table, "stable")
        assert (df["objective"] == 1.0).all()
        assert (df["value"] > 300.0).all(), df.loc[df["value"] <= 300.0, "value"].tolist()


#: Cells of the committed studies tuned again: each objective (a minimum by Brent's method,
#: a margin by bisection), each variant and both tables, the cheapest cells (2-6 s each).
RETUNED = [
    ("projection", "table2", "settling_time", "euler", 1.0, 0.1),
    ("printed", "table3", "iae", "pade1", 1.0, 0.2),
    ("printed", "table2", "stable", "pade1", 1.0, 0.2),
]


@pytest.mark.slow
@pytest.mark.parametrize("variant, table, objective, case, k, delay", RETUNED,
                         ids=["-".join(map(str, c[:4])) for c in RETUNED])
def test_the_committed_study_is_what_the_code_computes(variant, table, objective, case, k,
                                                       delay, tmp_path):
    """A golden check of the committed results against today's code: the cell tuned again,
    from the search its file records, finds the same value, objective and bracket. Brent's
    refinement stops within about 1e-8 of the optimum (scipy's xtol), so values agree to
    1e-6 relative; the grid and the bisection are exact. On failure: rerun
    scripts/studies/tune_tables.py and docs/studies.md follows."""
    df, meta = store.read_table(STUDY / f"{variant}-{table}-{objective}.parquet")
    old = df[(df["case"] == case) & (df["observer.k"] == k)
             & (df["measurement.delay"] == delay)].iloc[0]
    exp = select(tune_tables.experiment(table, variant),
                 {"case": [case], "observer.k": [k], "measurement.delay": [delay]})
    assert len(exp.runs) == 1  # (its run hash is not compared: it covers parameters added
    # since the study with defaults that change nothing, such as measurement.bias_v)
    s = tune(exp, TuneSpec(**meta["tune"]), tmp_path, jobs=1, backend="sequential")
    new = store.read_table(s.out / "tuned.parquet")[0].iloc[0]
    assert new["evaluations"] == old["evaluations"]
    for column in ("value", "objective", "upper"):
        assert new[column] == pytest.approx(old[column], rel=1e-6, nan_ok=True), column
