"""fcomp.studies.tune against optima and stability boundaries derived without fcomp (issue 14)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import optimize, signal
from typer.testing import CliRunner

from fcomp.experiment import config
from fcomp.sweep import store
from fcomp.cli import app
from fcomp.errors import ParameterError
from fcomp.sim.metrics import settling_time
from fcomp.studies.tune import TuneSpec, check_spec, read_tuned, select, solve, tune
from fcomp.report.tune_plot import tuning_figure
from fcomp.report.tune_report import render_tuned

KP, KV = 4.0, 20.0
LINEAR = {"friction.model": "none", "observer.compensation": False, "controller.Kp": KP,
          "controller.Kv": KV, "solver.step": 1e-3}


def _exp(base: dict, axes: dict | None = None, name: str = "t"):
    return config.from_dict({"name": name, "base": base,
                             "sweep": [axes or {"measurement.delay": [0.1]}]})


# -- the searches on plain functions -------------------------------------------------------

def test_minimise_finds_the_vertex_of_a_parabola_in_log_space():
    spec = TuneSpec("predictor.N", 0.1, 1000.0, log=True, xtol=1e-4)
    value, best, _ = solve(lambda n: (math.log10(n) - 1.3) ** 2, spec)
    assert abs(math.log10(value) - 1.3) < 2e-4 and best < 1e-7


def test_minimise_treats_inf_as_worse_and_reports_all_inf_as_no_value():
    spec = TuneSpec("reference.w_pc", 0.0, 1.0, grid=11, xtol=1e-6)
    # finite only on (0.55, 0.75): the optimum 0.6 must be found through the inf region
    value, best, _ = solve(lambda x: (x - 0.6) ** 2 if 0.55 < x < 0.75 else math.inf, spec)
    assert abs(value - 0.6) < 1e-5
    value, best, _ = solve(lambda x: math.inf, spec)
    assert math.isnan(value) and best == math.inf


@settings(max_examples=40, deadline=None)
@given(st.floats(0.101, 9.99))
def test_margin_brackets_a_stability_boundary_to_its_tolerance(boundary):
    spec = TuneSpec("predictor.N", 0.1, 10.0, log=True, objective="stable", grid=7, xtol=1e-4)
    lo, stable, hi = solve(lambda n: 1.0 if n <= boundary else 0.0, spec)
    assert stable == 1.0 and lo <= boundary < hi
    assert math.log10(hi) - math.log10(lo) <= 1e-4 * (1 + 1e-9)


def test_margin_at_the_bounds():
    spec = TuneSpec("predictor.N", 1.0, 10.0, objective="stable", grid=5)
    assert solve(lambda n: 1.0, spec)[0::2] == (10.0, pytest.approx(math.nan, nan_ok=True))
    lo, stable, hi = solve(lambda n: 0.0, spec)
    assert math.isnan(lo) and stable == 0.0 and hi == 1.0


@pytest.mark.parametrize("spec, needle", [
    (TuneSpec("predictor.NN", 1, 2), "predictor.N"),
    (TuneSpec("measurement.seed", 1, 2), "not a real-valued"),
    (TuneSpec("predictor.name", 1, 2), "not a real-valued"),
    (TuneSpec("metrics.settle_band", 0.01, 0.1), "unknown parameter"),
    (TuneSpec("predictor.N", 2, 1), "LOW < HIGH"),
    (TuneSpec("predictor.N", 0, 1, log=True), "LOW > 0"),
    (TuneSpec("predictor.N", 1, 2, objective="settle"), "settling_time"),
    (TuneSpec("predictor.N", 1, 2, grid=2), "--grid"),
])
def test_bad_specs_are_one_line_errors(spec, needle):
    with pytest.raises(ParameterError, match=needle):
        check_spec(spec)


# -- the closed loop -----------------------------------------------------------------------

def test_frictionless_loop_does_not_depend_on_N(tmp_path):
    """Without friction and compensation the predictor feeds nothing back: every N gives the
    same response, whose 2 % settling time is that of Kp Kv/((s + Kp)(s + Kv))."""
    exp = _exp({**LINEAR, "reference.filter": False, "solver.horizon": 5.0})
    s = tune(exp, TuneSpec("predictor.N", 0.1, 1000.0, log=True), tmp_path, jobs=1)
    rec = s.table.iloc[0]
    values = np.asarray(rec["eval_objectives"])
    assert len(values) >= 9 and np.ptp(values) == 0.0
    assert rec["objective"] == rec["config_objective"] == values[0]
    t = np.linspace(0.0, 5.0, 500001)
    y = signal.step(([KP * KV], np.polymul([1, KP], [1, KV])), T=t)[1]
    assert rec["objective"] == pytest.approx(settling_time(t, y, 1.0, 0.02), abs=2e-3)


def _ramp_form_response(w: float, t: np.ndarray) -> np.ndarray:
    """x(t) of the frictionless loop with the ramp-tracking controllers and the reference
    filter. With an exact Smith model the position loop sees its delay-free model: the
    velocity loop is T0v = (2 Kv s + Kv^2)/(s + Kv)^2 (C0v = 2 Kv + Kv^2/s of eq. (58) on
    1/s), the position loop C0p/(s + C0p) = (2 Kp s + Kp^2)/(s + Kp)^2 (eq. 64), in series
    with H_p(s) = w/(s + w) of eq. (67)."""
    num = np.polymul(np.polymul([2 * KV, KV**2], [2 * KP, KP**2]), [w])
    den = np.polymul(np.polymul([1, KV], [1, KV]), np.polymul([1, KP], [1, KP]))
    den = np.polymul(den, [1, w])
    return signal.step((num, den), T=t)[1]


def test_settling_time_is_shortest_where_the_overshoot_equals_the_band(tmp_path):
    """The ramp-form loop overshoots (its zeros at -Kp/2, -Kv/2); a slower reference filter
    removes the overshoot but slows the rise. The 2 % settling time falls with w_pc until
    the peak reaches 1.02, then jumps up (it is read after the peak): the optimum is the w_pc
    at which the overshoot is exactly the band, found here on the transfer function."""
    t = np.linspace(0.0, 10.0, 20001)  # 0.5 ms: the peak to 1e-6
    w_star = optimize.brentq(lambda w: _ramp_form_response(w, t).max() - 1.02, 2.0, 4.0,
                             xtol=1e-10)
    y = _ramp_form_response(w_star * (1 - 1e-9), t)
    t_star = float(t[np.argmax(y >= 0.98)])
    exp = _exp({**LINEAR, "controller.form": "ramp", "reference.filter": True,
                "solver.horizon": 10.0})
    spec = TuneSpec("reference.w_pc", 1.0, 10.0, log=True, objective="settling_time")
    rec = tune(exp, spec, tmp_path, jobs=1).table.iloc[0]
    # from below the jump, to the refinement's tolerance (1e-3 decades = 0.23 %)
    assert w_star * 10 ** (-2e-3) <= rec["value"] <= w_star * (1 + 1e-4)
    assert rec["objective"] == pytest.approx(t_star, abs=3e-3)
    assert rec["objective"] < rec["config_objective"]  # w_pc = 3 overshoots 2.8 %


def _ab(s, d):
    """A(s), B(s) of the characteristic function A + B e^{-Ts} of the frictionless
    step-form loop (eqs. 56, 57, 62, 63) with true delay T and model delay d, derived by
    hand: with D = e^{-Ts}, Dm = e^{-ds}, the velocity loop u0 = Kv (v_ref - D v -
    (1 - Dm) u0/s), v = u0/s, and the position loop v_ref = Kp (r - D x - (1 - T0v Dm)
    v_ref/s), x = v/s, T0v = Kv/(s + Kv), multiplied out by their denominators."""
    Dm = np.exp(-d * s)
    A = (s + KV) * s * (s + KV * (1 - Dm)) + KP * (s + KV - KV * Dm) * (s + KV * (1 - Dm))
    B = KV * ((s + KV) * s + KP * (s + KV - KV * Dm) + KP * (s + KV))
    return A, B


def _delay_margin(d: float) -> float:
    """The smallest true delay above d at which a root of A + B e^{-Ts} reaches the
    imaginary axis: |A(jw)| = |B(jw)| fixes the crossing frequency, the phase of -A/B the
    delay."""
    def gap(w):
        a, b = _ab(1j * w, d)
        return abs(a) - abs(b)

    w = np.linspace(1e-3, 200.0, 200001)
    g = gap(w)
    delays = []
    for i in np.flatnonzero(np.sign(g[:-1]) != np.sign(g[1:])):
        wc = optimize.brentq(gap, w[i], w[i + 1], xtol=1e-14)
        a, b = _ab(1j * wc, d)
        phase = -np.angle(-a / b)  # e^{-j wc T} = -A/B
        delays += [(phase + 2 * np.pi * n) / wc for n in range(-3, 4)]
    return min(T for T in delays if T > d)


@pytest.mark.slow  # some 20 runs of 100 s: about 5 s on an idle machine
def test_bisection_finds_the_delay_margin_of_a_mismatched_smith_loop(tmp_path):
    """The frictionless Smith loop whose model keeps d = 0.1 s is linear; it stays stable
    while the true delay is below the margin where a root of its characteristic function
    crosses the imaginary axis (0.1956 s for Kp = 4, Kv = 20). Near the boundary a run
    decays or grows slowly: at 100 s a decay rate under about 0.04/s is not settled, which
    (Re ds/dT = 30 /s at the crossing) moves the found boundary by about 0.001 s."""
    d = 0.1
    for s in (2.0j, 1.0 + 3.0j):  # the matched model (T = d) leaves the delay-free poles
        a, b = _ab(s, d)
        assert abs(a + b * np.exp(-d * s) - (s + KP) * (s + KV) ** 2) < 1e-9
    t_star = _delay_margin(d)
    assert t_star == pytest.approx(0.1956, abs=1e-4)
    exp = _exp({**LINEAR, "reference.filter": False, "controller.assumed_delay": d,
                "solver.horizon": 100.0})
    spec = TuneSpec("measurement.delay", 0.1, 0.4, objective="stable", grid=7, xtol=1e-4)
    rec = tune(exp, spec, tmp_path, jobs=2).table.iloc[0]
    assert rec["config_objective"] == 1.0  # the config's own delay, 0.1 s, is stable
    assert rec["upper"] - rec["value"] <= 1e-4 + 1e-12
    assert t_star - 0.003 <= rec["value"] <= t_star + 1e-4


def test_tuning_resumes_and_does_not_depend_on_the_workers(tmp_path):
    exp = _exp({**LINEAR, "controller.form": "ramp", "solver.horizon": 6.0},
               {"measurement.delay": [0.1, 0.2]})
    spec = TuneSpec("reference.w_pc", 1.0, 10.0, log=True)
    one = tune(exp, spec, tmp_path / "a", jobs=1)
    again = tune(exp, spec, tmp_path / "a", jobs=1)
    two = tune(exp, spec, tmp_path / "b", jobs=2)
    assert one.ran == one.evaluations + 2 - _shared(one.table) and again.ran == 0
    for other in (again, two):
        pd.testing.assert_frame_equal(one.table, other.table)
    df, meta = read_tuned(tmp_path / "a" / "t")
    assert meta["tune"]["param"] == "reference.w_pc" and len(df) == 2
    assert list(df["eval_values"].iloc[0]) == list(one.table["eval_values"].iloc[0])
    assert (tmp_path / "a" / "t" / "runs").is_dir()
    assert not (tmp_path / "a" / "t" / "responses").exists()  # evaluations keep no response


def _shared(table: pd.DataFrame) -> int:
    """Evaluations equal to a cell's own run (its config value on the grid)."""
    return sum(int(rec["config_value"] in list(rec["eval_values"])) for _, rec in table.iterrows())


def test_select_keeps_the_matching_cells_and_names_bad_axes(small_config):
    exp = config.load(small_config)
    chosen = select(exp, {"case": ["pade1"], "observer.k": [5]})
    assert [r.labels["measurement.delay"] for r in chosen.runs] == [0.1, 0.2]
    with pytest.raises(ParameterError, match="not a sweep axis"):
        select(exp, {"predictor.N": [1]})
    with pytest.raises(ParameterError, match="matches no run"):
        select(exp, {"case": ["euler"]})


def test_cli_tune_report_and_plot(small_config, tmp_path):
    runner = CliRunner()
    res = runner.invoke(app, ["tune", "--help"])
    assert res.exit_code == 0 and "Example" in res.output
    for metavar in ("--param KEY", "--bounds LOW HIGH", "--only KEY=VALUE", "-q, --quiet",
                    "-v, --verbose"):
        assert metavar in res.output
    assert "list[str]" not in res.output and "--where" not in res.output
    out = tmp_path / "res"
    args = ["tune", str(small_config), "--param", "predictor.N", "--bounds", "1", "100",
            "--log", "--grid", "3", "--xtol", "0.5", "--only", "case=pade1",
            "--only", "observer.k=5", "--out", str(out), "--quiet", "--format", "markdown"]
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    # the paper prints N = 100 in that cell; the fixture overrides it with N = 1
    assert "| 1st order Pade inverse, k=5 | 0.2 | 100 | 1 |" in res.output
    # T_d = 0.1: the lowest grid point, N = 1, settles soonest: tuned to the lower bound.
    # The config's own value's settling time is that of the cell simulated directly.
    from fcomp.experiment.config import single
    from fcomp.sim.metrics import result_metrics
    from fcomp.sim.simulate import simulate

    params, conventions = single(small_config, {"observer.k": 5, "measurement.delay": 0.1},
                                 case="pade1")
    settle = result_metrics(simulate(params), conventions)["settling_time"]
    assert f"| 1st order Pade inverse, k=5 | 0.1 | 100 | 100 | {settle:.3f} | ≤1 |" in res.output
    assert "lower bound (1 of 2 cells)" in res.output
    tuned = out / "small" / "tuned.parquet"
    df, meta = read_tuned(tuned)
    assert df.loc[df["measurement.delay"] == 0.1, "config_objective"].item() == settle
    from importlib import metadata

    # (the command line is this process's, pytest's, under CliRunner: tests/test_sweep_control
    # checks it on a real command)
    assert meta["provenance"]["fcomp"] == metadata.version("fcomp")  # the installed fcomp
    assert {"git_commit", "date", "numba", "host"} <= set(meta["provenance"])
    res = runner.invoke(app, ["report", str(out)])
    assert res.exit_code == 0 and "tuned in [1, 100]" in res.output, res.output
    res = runner.invoke(app, ["plot", str(out / "small")])
    assert res.exit_code == 0 and (out / "small" / "tuned.png").is_file()
    # a tuning result under another name, as results/studies/tune/ holds them
    copy = tmp_path / "studies" / "a-iae.parquet"
    copy.parent.mkdir()
    copy.write_bytes(tuned.read_bytes())
    res = runner.invoke(app, ["report", str(copy), "--width", "80"])
    assert res.exit_code == 0 and "k=5" in res.output, res.output
    assert max(map(len, res.output.splitlines())) <= 80
    res = runner.invoke(app, ["plot", str(copy)])
    assert res.exit_code == 0 and copy.with_suffix(".png").is_file(), res.output
    res = runner.invoke(app, ["plot", str(copy), "--metric", "iae"])
    assert res.exit_code == 2 and "--metric: draws a sweep's results" in res.output
    (copy.parent / "b-stable.parquet").write_bytes(tuned.read_bytes())
    res = runner.invoke(app, ["plot", str(copy.parent)])
    assert res.exit_code == 2 and "holds 2 tuning results; name one: a-iae.parquet, " \
        "b-stable.parquet" in res.output
    (tmp_path / "x.parquet").write_text("not parquet")
    res = runner.invoke(app, ["report", str(tmp_path / "x.parquet")])
    assert res.exit_code == 2 and "x.parquet: not a tuning result" in res.output
    bad = runner.invoke(app, ["tune", str(small_config), "--param", "predictor.M",
                              "--bounds", "1", "2", "--out", str(out)])
    assert bad.exit_code == 2 and "--param" in bad.output and "Traceback" not in bad.output
    bad = runner.invoke(app, args[:-2] + ["--only", "k=5"])
    assert bad.exit_code == 2 and "--only k: unknown key 'k'" in bad.output


def test_cli_tune_merges_a_second_tuning_and_refuses_another_search(small_config, tmp_path):
    runner = CliRunner()
    out = tmp_path / "res"
    base = ["tune", str(small_config), "--param", "predictor.N", "--bounds", "1", "100",
            "--log", "--grid", "3", "--xtol", "0.5", "--out", str(out), "--only", "case=pade1",
            "--only", "observer.k=5"]
    res = runner.invoke(app, [*base, "--only", "measurement.delay=0.1"])
    assert res.exit_code == 0, res.output
    # not a terminal: a line per round, with the evaluations it runs
    assert "tune round 1: 0/" in res.output and "evaluations done" in res.output
    # the deprecated --where still selects, and says so
    res = runner.invoke(app, [*base, "--where", "measurement.delay=0.2", "-v"])
    # this cell diverges at every N of the grid: its table is written, and nothing tuned
    # is exit 1 (as failed runs are)
    assert res.exit_code == 1 and "nothing tuned" in res.output, res.output
    assert "--where is deprecated; use --only" in res.output
    assert "predictor.N=" in res.output and "] ok:" in res.output  # -v: a line per evaluation
    assert "(2 cells in the file with those of a former tuning)" in res.output
    df, _ = read_tuned(out / "small")
    assert sorted(df["measurement.delay"]) == [0.1, 0.2]
    other = [*base, "--objective", "iae", "--only", "measurement.delay=0.1", "-q"]
    res = runner.invoke(app, other)
    assert res.exit_code == 2 and "holds a tuning of predictor.N for settling_time" in \
        res.output and "--replace" in res.output
    assert len(read_tuned(out / "small")[0]) == 2  # untouched
    res = runner.invoke(app, [*other, "--replace"])
    assert res.exit_code == 0, res.output
    df, meta = read_tuned(out / "small")
    assert meta["tune"]["objective"] == "iae" and len(df) == 1


def test_tuning_figure_and_text_report(tmp_path):
    exp = _exp({**LINEAR, "reference.filter": False, "solver.horizon": 3.0},
               {"measurement.delay": [0.1, 0.2]})
    s = tune(exp, TuneSpec("measurement.delay", 0.05, 0.5, objective="stable", grid=4,
                           xtol=0.05), tmp_path, jobs=1)
    text = render_tuned(s.table, s.meta)
    assert "stable\n" not in text.splitlines()[0] and "up to" in text and "T_d" in text
    png = tuning_figure(s.out, tmp_path / "f.png")
    assert png.stat().st_size > 1000
    with pytest.raises(ParameterError, match="no tuning result"):
        tuning_figure(tmp_path / "nothing", tmp_path / "g.png")
    assert store.read_table(s.out / "tuned.parquet")[1]["tune"]["objective"] == "stable"


@pytest.mark.parametrize("width", [80, 100])
def test_committed_tuning_and_robustness_reports_fit_the_width(width):
    """Every committed tuning result (results/studies/tune/, under their own names) and the
    robustness study print within the width, as the paper tables do (issue 21)."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[1] / "results" / "studies"
    runner = CliRunner()
    res = runner.invoke(app, ["report", str(root / "tune"), "--width", str(width)])
    assert res.exit_code == 0, res.output
    assert res.output.count("predictor.N tuned in [0.1, 1000]") == 12
    res2 = runner.invoke(app, ["report", str(root / "robust_table3"), "--width", str(width)])
    assert res2.exit_code == 0 and "median [5 %, 95 %]" in res2.output
    for text in (res.output, res2.output):
        assert max(map(len, text.splitlines())) <= width


def test_a_margin_is_marked_only_when_stable_up_to_the_bound_and_latex_fits_a_page():
    from pathlib import Path

    root = Path(__file__).resolve().parents[1] / "results" / "studies"
    runner = CliRunner()
    path = root / "tune" / "projection-table2-stable.parquet"
    res = runner.invoke(app, ["report", str(path), "--width", "0"])
    lines = {" ".join(line.split()[:5]): line for line in res.output.splitlines()}
    # 991 is a margin found below the bound (unstable from 1000): no mark; at T_d = 0.2 the
    # run is stable up to 1000, so the margin may lie beyond it
    assert lines["Euler approximation, k=1 0.1 100"].split()[-3:] == ["991", "1e+03", "16"]
    assert "≥1e+03" in lines["Euler approximation, k=1 0.2 100"]
    assert "unstable from: none found, stable up to the upper bound" in res.output
    res = runner.invoke(app, ["report", str(path), "--format", "latex"])
    assert res.exit_code == 0 and "\\label{tab:table2-tuned-predictor.N-stable}" in res.output
    assert "$\\geq$1e+03" in res.output and "\\small" in res.output
    tex = runner.invoke(app, ["report", str(root / "robust_table3"), "--format", "latex"])
    assert tex.exit_code == 0 and "\\begin{tabular}{@{}p{0.25\\linewidth}rrrrrrr@{}}" in tex.output
    # a median over its quantiles; "\\[" would read the quantiles as a length
    assert "0.569\\\\{}[0.394, 0.665]" in tex.output and "\\\\[" not in tex.output
