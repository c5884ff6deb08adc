"""The paper reproduction (issue 4): Tables 2 and 3 rerun from scratch in CI.

Three kinds of check:
1. against the committed results/ (golden files, to catch change): every number equal to
   1e-9, so a change that moves a number shows up here and is then a deliberate update;
2. against the paper: no cell that is within tolerance in the committed baseline may fall
   outside it (fcomp check --baseline results);
3. the qualitative claims of the paper's text, as assertions on our numbers. Claims that our
   reproduction does not support are strict xfails with the reason (docs/reproduction.md),
   so that a model change that makes them pass is noticed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from fcomp.experiment import config
from fcomp.sweep import store
from fcomp.report.reproduce import check
from fcomp.sweep.runner import sweep
from fcomp.sim.simulate import simulate

pytestmark = pytest.mark.slow
ROOT = Path(__file__).resolve().parents[1]
COMMITTED = ROOT / "results"
IGNORE = ["wall_time", "fcomp_version"]


@pytest.fixture(scope="module")
def fresh(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("reproduction")
    for name in ("table2", "table3"):  # as make reproduce sweeps them (about 2 min)
        sweep(config.load(ROOT / "configs" / f"{name}.toml"), out, jobs=2,
              check_conditioning=True)
    return out


def _metrics(root: Path, name: str) -> pd.DataFrame:
    df, _ = store.read_table(root / name / "metrics.parquet")
    return df.drop(columns=IGNORE)


@pytest.mark.parametrize("name", ["table2", "table3"])
def test_fresh_sweep_equals_committed_results(fresh, name):
    ours, golden = _metrics(fresh, name), _metrics(COMMITTED, name)
    pd.testing.assert_frame_equal(ours, golden, check_exact=False, rtol=0, atol=1e-9)


def test_no_cell_regresses_against_the_paper(fresh):
    lines, regressions = check(fresh, baseline=COMMITTED)
    assert regressions == 0, "\n".join(lines)


def _cell(root, table, case, k, delay, metric):
    df = _metrics(root, table)
    sel = (df["case"] == case) & np.isclose(df["measurement.delay"], delay)
    if k is not None:
        sel &= df["observer.k"] == k
    return float(df.loc[sel, metric].iloc[0])


@pytest.mark.parametrize("table, k", [(2, 5), (3, 3)])
def test_exact_velocity_reaches_friction_free_steady_state(fresh, table, k):
    for d in (0.1, 0.2, 0.3):
        assert abs(_cell(fresh, f"table{table}", "exact", k, d, "steady_state") - 1.0) <= 0.01


@pytest.mark.parametrize("table", [2, 3])
def test_without_compensation_steady_state_falls_with_delay(fresh, table):
    ss = [_cell(fresh, f"table{table}", "no_compensation", None, d, "steady_state")
          for d in (0.1, 0.2, 0.3)]
    assert ss[0] > ss[1] > ss[2]


@pytest.mark.xfail(strict=True, reason=(
    "not reproduced: with the projection of a_hat the 'without prediction' rows already reach "
    "1.00, and heun/pade2 at k=1, T_d=0.1 and several T_d=0.3 cells end 0.01-0.02 lower "
    "(docs/reproduction.md, claim 3)"))
def test_lugre_every_predictor_improves_on_no_prediction(fresh):
    worse = []
    for k in (1, 3):
        for d in (0.1, 0.2, 0.3):
            base = abs(1 - _cell(fresh, "table3", "none", k, d, "steady_state"))
            for case in ("euler", "pade1", "heun", "pade2"):
                err = abs(1 - _cell(fresh, "table3", case, k, d, "steady_state"))
                if not err <= base + 1e-3:
                    worse.append((case, k, d, err, base))
    assert not worse, worse


@pytest.mark.parametrize("table", [2, 3])
def test_heun_and_pade2_nearly_equal(fresh, table):
    df = _metrics(fresh, f"table{table}")
    key = ["observer.k", "measurement.delay"]
    h = df[df["case"] == "heun"].set_index(key)
    p = df[df["case"] == "pade2"].set_index(key)
    for m in ("rise_time", "steady_state"):
        diff = (h[m] - p[m]).abs()
        assert (diff[diff.notna()] <= 0.02).all(), diff


def _figure_run(name: str, case: str):
    exp = config.load(ROOT / "configs" / f"{name}.toml")
    run = next(r for r in exp.runs if r.labels.get("case") == case)
    return simulate(run.params)


@pytest.mark.xfail(strict=True, reason=(
    "not reproduced: the stuck position of eqs. (56), (62) with Coulomb friction is "
    "1 - a_c (1/Kv + T_d)(1/Kp + 1/Kv + T_d) = 0.951, not 0.968; the same factor 0.65 "
    "separates our no-compensation steady states from Tables 2-3 (docs/reproduction.md)"))
def test_fig8_square_wave_without_compensation_settles_at_0968():
    r = _figure_run("fig8", "no_compensation")
    t, x = r.t, r["x"]
    up = x[(t > 4.0) & (t < 5.0)]  # end of the first positive half period (period 10 s)
    down = x[(t > 9.0) & (t < 10.0)]
    assert abs(up.mean() - 0.968) <= 0.01
    assert abs(down.mean() + 0.968) <= 0.01


def test_fig9_triangle_without_compensation_has_08_percent_error():
    r = _figure_run("fig9", "no_compensation")
    t, err = r.t, r["r"] - r["x"]
    rising = err[(t > 11.0) & (t < 12.0)]  # on the rising ramp of the second period
    assert abs(rising.mean() - 0.008) <= 0.002


@pytest.mark.parametrize("predictor", [
    "exact",
    pytest.param("pade1", marks=pytest.mark.xfail(strict=True, reason=(
        "not reproduced: at t = T_d the unfiltered step drives a_hat to its bound; once the "
        "mass rests G = 0 and e freezes near -0.12 (docs/reproduction.md, claim 7)"))),
])
def test_fig6_estimation_error_vanishes_for_k5_and_k10(predictor):
    exp = config.load(ROOT / "configs" / "fig6.toml")
    for run in exp.runs:
        if run.params.predictor.name == predictor and run.params.observer.k in (5, 10):
            r = simulate(run.params)
            assert r.status == "ok"
            assert abs(r["e"][-1]) <= 0.05 * abs(r["e"][0])
