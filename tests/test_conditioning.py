"""The conditioning check and what it rests on (issue 19): creep is not rest, a run whose
value a sub-resolution perturbation decides is marked, one that has a value is not, and the
well-posed sign variants tend to the printed law.

Oracles: plain RK4 at a step 100x finer than rk4_events' (an independent integration of
the same equations, which does not locate switches), the printed sgn law as the limit of
its variants, and arithmetic on hand-made values for the spread.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from fcomp.experiment import config
from fcomp.experiment.conditioning import (CAUSE, CONDITIONED, PERTURBATIONS, REST_READING,
                                           perturbed, spread, with_spreads)
from fcomp.sim.metrics import result_metrics
from fcomp.sim.packing import pack
from fcomp.model.params import make_params
from fcomp.report.tables import report
from fcomp.report.reproduce import check
from fcomp.sweep.runner import sweep
from fcomp.sim.simulate import simulate

ROOT = Path(__file__).resolve().parents[1]
TABLE2 = ROOT / "configs" / "table2.toml"
TOL = {"rise_time": 0.01, "settling_time": 0.01, "steady_state": 1e-3}


def _cell(case: str, k: float, delay: float, **sets):
    """Parameters and metric conventions of a Table 2 cell (fcomp.experiment.config.single)."""
    return config.single(TABLE2, {"observer.k": k, "measurement.delay": delay, **sets},
                         case=case)


def _metrics(case, k, delay, **sets):
    p, m = _cell(case, k, delay, **sets)
    r = simulate(p)
    assert r.status == "ok"
    return result_metrics(r, m)


def _close(a, b, what):
    for metric, tol in TOL.items():
        assert abs(a[metric] - b[metric]) <= tol, (what, metric, a[metric], b[metric])


def test_a_creeping_mass_is_not_at_rest_and_its_metrics_need_no_tolerance():
    """Table 2, pade1, k = 5, T_d = 0.1: the mass creeps to the set point with v decaying
    towards 0. With a rest threshold of 1e-9 m/s it was declared at rest and hunted around
    the set point until 9.9 s. By default it creeps: the same metrics at h, h/2 and h/4.
    (Converged is not conditioned: under 1e-12 m/s of noise on v_o the check's range is
    1.07-9.89 s, and plain RK4, whose rounding is such a perturbation, gives 1.20 s at
    1e-5 s and 1.08 s at 5e-6 s, so it is no oracle here.)"""
    p, _ = _cell("pade1", 5, 0.1)
    assert p.friction.rest_velocity == 0.0
    runs = [_metrics("pade1", 5, 0.1, **{"solver.step": h}) for h in (1e-3, 5e-4, 2.5e-4)]
    for other in runs[1:]:
        _close(runs[0], other, "rk4_events at a smaller step")
    assert runs[0]["settling_time"] < 1.3  # settles with the creep, no hunting
    # the stiction reading is an option, and it decides this run
    read = _metrics("pade1", 5, 0.1, **{"friction.rest_velocity": REST_READING})
    assert read["settling_time"] > 5



@pytest.mark.parametrize("reading, settles", [(1e-5, 38.98), (1e-7, 11.59), (1e-9, 38.37),
                                              (1e-11, 35.91), (1e-13, 35.82), (0.0, 1.22)])
def test_the_stiction_reading_decides_a_creeping_run(reading, settles):
    """Table 2, pade1, k = 1, T_d = 0.1: the settling times docs/model.md quotes, to the
    tolerance of the step check. Measured, not derived: what the test asserts is that no
    reading is small enough to give the creeping run's 1.22 s (the issue's counterexample
    to 'the same for every value from 1e-11 to 1e-5 m/s')."""
    m = _metrics("pade1", 1, 0.1, **{"friction.rest_velocity": reading})
    assert abs(m["settling_time"] - settles) <= TOL["settling_time"]

@pytest.fixture(scope="module")
def checked(tmp_path_factory) -> Path:
    """Two Table 2 runs swept with --check-conditioning: 'none', k = 5, T_d = 0.3 (the mass
    sticks, then sgn(v_o) is taken of a v_o that is exactly 0) and 'exact', k = 5,
    T_d = 0.2 (a run plain RK4 converges on)."""
    out = tmp_path_factory.mktemp("conditioning")
    exp = config.load(TABLE2)
    sweep(exp, out, jobs=1, backend="sequential", check_conditioning=True,
          only={"observer.k": [5], "case": ["none", "exact"], "measurement.delay": [0.2, 0.3]})
    return out


def _row(out: Path, case: str, delay: float):
    import pandas as pd

    df = pd.read_parquet(out / "table2" / "metrics.parquet")
    sel = (df["case"] == case) & np.isclose(df["measurement.delay"], delay)
    assert sel.sum() == 1
    return df[sel].iloc[0]


def test_the_check_marks_a_run_that_the_sign_at_zero_decides(checked):
    """Where v_o is exactly 0 the printed sgn(v_o) is 0; an offset of 1e-9 m/s, far below
    any sensor's resolution, makes it +-1 and moves the steady state by about 0.002."""
    row = _row(checked, "none", 0.3)
    assert row[CONDITIONED] == False  # noqa: E712 (a nullable boolean)
    assert row["steady_state_spread"] > 1e-3
    assert "v_o offset" in row[CAUSE]
    # an independent look: plain RK4 at 1e-5 s, whose chatter does not take sgn(0) = 0,
    # ends outside the tolerance of the event method's value, inside the check's range
    rk4 = _metrics("none", 5, 0.3, **{"solver.method": "rk4", "solver.step": 1e-5})
    assert abs(rk4["steady_state"] - row["steady_state"]) > 1e-3
    assert row["steady_state_low"] - 1e-3 <= rk4["steady_state"] <= row["steady_state_high"] + 1e-3


def test_the_check_does_not_mark_a_run_both_methods_agree_on(checked):
    row = _row(checked, "exact", 0.2)
    assert row[CONDITIONED] == True  # noqa: E712
    for metric, tol in TOL.items():
        assert row[metric + "_spread"] <= tol
    rk4 = _metrics("exact", 5, 0.2, **{"solver.method": "rk4", "solver.step": 1e-5})
    _close(dict(row), rk4, "plain rk4 at 1e-5 s")


def test_report_and_check_show_the_range_of_a_cell_without_a_single_value(checked):
    text = report(checked / "table2", width=200)
    row = _row(checked, "none", 0.3)
    low, high = row["steady_state_low"], row["steady_state_high"]
    assert f"{low:.3f}-{high:.3f}§" in text
    assert "no single value" in text
    lines, regressions = check(checked / "table2")
    assert regressions == 0
    assert any(line.startswith("  no single value Cancellation without prediction, k=5 "
                               "T_d=0.3 steady_state") for line in lines)
    csv = report(checked / "table2", fmt="csv")
    assert "conditioned" in csv.splitlines()[0] and "in_range" in csv.splitlines()[0]


def test_the_perturbed_runs_of_a_run_are_distinct_and_act_on_it():
    exp = config.load(TABLE2)
    coulomb = next(r for r in exp.runs if r.labels.get("case") == "pade1")
    runs = perturbed(coulomb)
    assert len(runs) == len(PERTURBATIONS)  # every one acts under rk4_events with Coulomb
    assert len({r.run_hash for r in runs} | {coulomb.run_hash}) == len(runs) + 1
    lugre = config.load(ROOT / "configs" / "table3.toml").runs[10]
    assert len(perturbed(lugre)) == len(PERTURBATIONS) - 1  # LuGre has no stuck mode


def test_spread_of_missing_and_present_values():
    assert spread([1.0, 3.0, 2.0]) == (1.0, 3.0, 2.0)
    low, high, width = spread([math.nan, math.nan])
    assert math.isnan(low) and math.isnan(high) and math.isnan(width)
    assert spread([1.0, math.nan]) == (1.0, 1.0, math.inf)


def test_a_failed_perturbed_run_leaves_its_run_unconditioned():
    import pandas as pd

    metrics = {"rise_time": 0.5, "settling_time": 1.0, "steady_state": 1.0,
               "overshoot": 0.0, "peak": 1.0, "peak_time": 2.0, "iae": 0.1, "final_abs_e": 0}
    df = pd.DataFrame([{"run_hash": "a", "status": "ok", **metrics}])
    failed = {"run_hash": "b", "status": "diverged", **{k: math.nan for k in metrics}}
    out = with_spreads(df, {"a": [("half step", failed)]})
    assert out[CONDITIONED].iloc[0] == False  # noqa: E712
    assert out["settling_time_spread"].iloc[0] == math.inf
    assert out[CAUSE].iloc[0] == "half step (diverged)"


@pytest.mark.parametrize("sign", ["deadband", "tanh"])
def test_the_sign_variants_tend_to_the_printed_law_on_a_conditioned_run(sign):
    """'exact', k = 5, T_d = 0.2 (conditioned, above): as eps -> 0 the dead band and tanh
    give the printed sgn's metrics; at eps = 1e-2 m/s they differ from it."""
    printed = _metrics("exact", 5, 0.2)
    for eps in (1e-6, 1e-8):
        _close(_metrics("exact", 5, 0.2, **{"observer.sign": sign, "observer.sign_eps": eps}),
               printed, f"{sign} at eps = {eps:g}")
    wide = _metrics("exact", 5, 0.2, **{"observer.sign": sign, "observer.sign_eps": 1e-2})
    assert abs(wide["settling_time"] - printed["settling_time"]) > 0.05


@pytest.mark.parametrize("sign, v, expected", [
    ("sgn", 1e-300, 1.0), ("sgn", 0.0, 0.0), ("sgn", -2.0, -1.0),
    ("deadband", 0.9e-3, 0.0), ("deadband", -1.1e-3, -1.0), ("deadband", 0.0, 0.0),
    ("tanh", 1e-3, math.tanh(1.0)), ("tanh", -2e-3, -math.tanh(2.0)), ("tanh", 0.0, 0.0),
])
def test_compensation_sign(sign, v, expected):
    from fcomp.sim.blocks.observer import compensation_sign

    p = pack(make_params({"observer.sign": sign, "observer.sign_eps": 1e-3}))
    assert compensation_sign(p, v) == pytest.approx(expected, rel=1e-15)


def _script(name: str):
    """A study script of scripts/studies/ as a module."""
    import importlib.util

    path = ROOT / "scripts" / "studies" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _generated(doc: Path, start: str) -> str:
    text = doc.read_text()
    begin = text.index("\n", text.index(start)) + 1
    return text[begin:text.index("<!-- end of the generated part -->", begin)]


def test_conditioning_md_is_the_committed_results_and_rk4_runs():
    """docs/conditioning.md's per-run table, rendered again from results/<table>/metrics.
    parquet and the kept RK4 sweeps (results/studies/conditioning/): a stale page fails."""
    ev = _script("conditioning_evidence")
    assert _generated(ROOT / "docs" / "conditioning.md",
                      "<!-- generated by: python scripts/studies/conditioning_evidence.py") \
        == ev.render()


def test_reproduction_md_sign_table_is_the_study_files():
    """docs/reproduction.md's table of the compensation's sign variants, rendered again
    from results/studies/sign/ (scripts/studies/sign_variants.py)."""
    sv = _script("sign_variants")
    assert _generated(ROOT / "docs" / "reproduction.md",
                      "<!-- generated by: python scripts/studies/sign_variants.py") \
        == sv.render() + "\n"
