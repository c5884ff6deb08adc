"""Figures (issue 13): metrics of a sweep against its parameters without simulating again,
in the format the suffix names; the paper's figures with lines told apart, paper names in
the legends, coinciding lines named; the figure of fcomp run."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from fcomp.experiment import config
from fcomp.cli import app
from fcomp.errors import ParameterError
from fcomp.report.plot import PALETTE, _keep, _styles, check_panels, coinciding, value_label

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "results"
runner = CliRunner()
MAGIC = {".png": b"\x89PNG", ".pdf": b"%PDF", ".svg": b"<?xml"}


@pytest.mark.parametrize("suffix", [".png", ".pdf", ".svg"])
def test_metric_against_an_axis_in_the_suffix_format(tmp_path, suffix):
    """Drawn from metrics.parquet alone: the kernel (numba) is not even imported."""
    out = tmp_path / f"settling{suffix}"
    code = f"""
import sys
from typer.testing import CliRunner
from fcomp.cli import app
res = CliRunner().invoke(app, ["plot", {str(RESULTS / "table2")!r}, "--metric",
    "settling_time", "--x", "measurement.delay", "--hue", "case", "--out", {str(out)!r}])
assert res.exit_code == 0, res.output
assert "numba" not in sys.modules and "fcomp.sim.kernel" not in sys.modules
"""
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert out.read_bytes().startswith(MAGIC[suffix])


def test_heat_map_needs_one_run_per_cell(tmp_path):
    out = tmp_path / "map.png"
    args = ["plot", str(RESULTS / "table3"), "--metric", "steady_state", "--x",
            "measurement.delay", "--y", "case", "--out", str(out)]
    res = runner.invoke(app, args)
    assert res.exit_code == 2 and "observer.k" in res.output and not out.exists()
    res = runner.invoke(app, [*args, "--only", "observer.k=3"])
    assert res.exit_code == 0, res.output
    from matplotlib.image import imread

    assert imread(out).shape[:2] == (int(4.8 * 110), int(7.5 * 110))


@pytest.mark.parametrize("args, needle", [
    (["--metric", "settling_time", "--x", "delay"], "measurement.delay"),
    (["--metric", "settling", "--x", "measurement.delay"], "settling_time"),
    (["--x", "measurement.delay"], "--metric"),
    (["--metric", "iae", "--x", "case", "--out", "x.jpg"], ".png"),
])
def test_bad_metric_plots_exit_2_in_one_line(args, needle, tmp_path):
    res = runner.invoke(app, ["plot", str(RESULTS / "table2"), *args],
                        catch_exceptions=False)
    assert res.exit_code == 2 and needle in res.output, res.output
    assert "Traceback" not in res.output


def test_metric_options_need_results_not_a_config():
    res = runner.invoke(app, ["plot", "fig6", "--metric", "iae", "--x", "observer.k"])
    assert res.exit_code == 2 and "results directory" in res.output


def test_coinciding_lines_are_grouped_by_their_rms_difference():
    t = np.linspace(0, 1, 1001)
    a = np.sin(6 * t)
    lines = [("a", a), ("b", a + 0.005), ("c", a + 0.2), ("d", a + 0.205)]
    assert coinciding(lines) == [["a", "b"], ["c", "d"]]
    assert coinciding([("a", a), ("c", a + 0.2)]) == []


def test_the_horizon_sample_is_not_drawn():
    """A square wave switches exactly at t = 20 s, the horizon: its last sample would draw a
    jump of r - x that the run never responds to (Figure 8's spike)."""
    t = np.linspace(0, 20, 20001)
    assert not _keep(t, None)[-1] and _keep(t, None)[-2]
    assert _keep(t, 6.0).sum() == 6001


def test_legend_names_are_the_papers():
    assert value_label("observer.k", 5.0) == "k = 5"
    assert value_label("predictor.name", "pade1") == "1st order Pade inverse"
    assert value_label("case", "no_friction") == "No friction exists"
    assert value_label("measurement.delay", 0.1) == "T_d = 0.1"


def test_lines_differ_in_style_by_predictor_and_in_colour_by_gain():
    exp = config.load("fig6")
    styles = _styles(exp.runs, ("predictor.name", "observer.k"))
    by_run = {(r.params.predictor.name, r.params.observer.k): s for r, s in zip(exp.runs, styles)}
    assert by_run[("exact", 1.0)]["ls"] != by_run[("pade1", 1.0)]["ls"]
    assert by_run[("exact", 1.0)]["color"] == by_run[("pade1", 1.0)]["color"]
    assert len({(s["ls"], s["color"]) for s in styles}) == len(styles)
    # k is told apart by marker as well as colour (not by colour alone), from a
    # colour-blind-safe palette
    assert by_run[("exact", 1.0)]["marker"] == by_run[("pade1", 1.0)]["marker"]
    assert len({by_run[("exact", k)]["marker"] for k in (1.0, 5.0, 10.0)}) == 3
    assert {s["color"] for s in styles} <= set(PALETTE)
    one = _styles(config.load("fig7").runs, ("observer.k",))
    assert len({s["ls"] for s in one}) == len({s["color"] for s in one}) == 3
    assert len({s["marker"] for s in one}) == 3


def test_sweep_lines_differ_beyond_the_palette_and_the_legend_is_outside():
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from fcomp.sweep.store import read_table
    from fcomp.report.sweep_plot import build_metric_figure, line_style

    looks = [tuple(sorted(line_style(i).items())) for i in range(63)]
    assert len(set(looks)) == 63  # 7 colours x 9 markers: none alike, colours repeat
    assert line_style(0)["color"] == line_style(7)["color"]
    assert line_style(0)["ls"] != line_style(7)["ls"] and \
        line_style(0)["marker"] != line_style(7)["marker"]
    df, meta = read_table(RESULTS / "table3" / "metrics.parquet")
    fig = build_metric_figure(df, meta, "settling_time", "measurement.delay", hue="case")
    FigureCanvasAgg(fig).draw()
    ax, legend = fig.axes[0], fig.legends[0]
    assert len(ax.lines) == 14 and len(legend.get_texts()) == 14
    assert not legend.get_window_extent().overlaps(ax.get_window_extent())
    part = df[df["observer.k"] == 3]
    fig = build_metric_figure(part, meta, "settling_time", "measurement.delay", hue="case",
                              logy=True, only={"observer.k": [3], "case": ["heun", "euler"]})
    assert ax.get_yscale() == "linear" and fig.axes[0].get_yscale() == "log"
    assert " ".join(fig.get_suptitle().split()).endswith(
        "(k = 3, Heun's method or Euler approximation)")


def test_plot_logy_and_only_through_the_command_line(tmp_path):
    out = tmp_path / "s.svg"
    res = runner.invoke(app, ["plot", str(RESULTS / "table3"), "--metric", "settling_time",
                              "--x", "measurement.delay", "--hue", "case", "--only",
                              "observer.k=3", "--logy", "--out", str(out)])
    assert res.exit_code == 0, res.output
    svg = out.read_text()
    assert "(k = 3)" in svg and "settling time [s] (log scale)" in svg
    res = runner.invoke(app, ["plot", "fig6", "--logy"])
    assert res.exit_code == 2 and "--logy" in res.output


def test_marks_must_name_a_panel_and_a_run(tmp_path):
    text = (ROOT / "configs" / "fig8.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace('panel = "x"', 'panel = "v"'))
    with pytest.raises(ParameterError, match="plot.mark"):
        check_panels(config.load(bad))
    bad.write_text(text.replace('where = { case = "no_compensation" }',
                                'where = { case = "nothing" }'))
    with pytest.raises(ParameterError, match="matches no run"):
        check_panels(config.load(bad))


def test_a_figure_config_draws_in_the_suffix_format(tmp_path):
    out = tmp_path / "fig7.svg"
    res = runner.invoke(app, ["plot", "fig7", "--out", str(out)])
    assert res.exit_code == 0, res.output
    svg = out.read_text()
    assert "coinciding lines" in svg and "k = 10" in svg  # the three gains draw one line


def test_run_plot_has_a_title_units_and_refuses_unknown_types(tmp_path):
    res = runner.invoke(app, ["run", "--set", "solver.horizon=2", "--plot",
                              str(tmp_path / "run.jpg")])
    assert res.exit_code == 2 and ".svg" in res.output and "status" not in res.output
    out = tmp_path / "run.svg"
    res = runner.invoke(app, ["run", "--set", "solver.horizon=2", "--set", "observer.k=3",
                              "--plot", str(out)])
    assert res.exit_code == 0, res.output
    svg = out.read_text()
    for text in ("fcomp run: defaults, solver.horizon = 2, observer.k = 3", "position [m]",
                 "control force u [N]", "t [s]", "k = 3, T_d = 0.1 s", "N = 100"):
        assert text in svg, text


def test_run_plot_zooms_to_the_transient_and_marks_rise_settling_and_band(tmp_path):
    from types import SimpleNamespace

    from fcomp.model.params import SimParams
    from fcomp.report.plot import transient_end

    params = SimParams()
    run = SimpleNamespace(status="ok", t=np.linspace(0, 40, 4001), params=params)
    assert transient_end(run, {"settling_time": 1.16}) == pytest.approx(2.32)
    assert transient_end(run, {"settling_time": 0.5}) == pytest.approx(1.5)  # 1 s past it
    assert transient_end(run, {"settling_time": float("nan")}) == 40.0  # never settled
    out = tmp_path / "cell.svg"
    args = ["run", "table2", "--case", "heun", "--set", "observer.k=5", "--set",
            "measurement.delay=0.3", "--plot", str(out)]
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    svg = out.read_text()
    # the axis ends at twice the cell's settling time, of the 40 s run; the marks are the
    # cell's metrics, simulated here directly
    from fcomp.experiment.config import single
    from fcomp.sim.metrics import result_metrics
    from fcomp.sim.simulate import simulate

    cell, conventions = single("table2", {"observer.k": 5, "measurement.delay": 0.3},
                               case="heun")
    m = result_metrics(simulate(cell), conventions)
    settle, rise = m["settling_time"], m["rise_time"]
    assert 0.0 < rise < settle < 20.0
    for text in ("k = 5, T_d = 0.3 s, Heun's method, N = 1", f"t to {2 * settle:.3g} of 40 s",
                 f"settled: {settle:.4g} s", "±1% band", f"rise 10%-90%: {rise:.3g} s"):
        assert text in svg, text
    res = runner.invoke(app, [*args, "--whole"])
    assert res.exit_code == 0 and "t to" not in out.read_text()
    res = runner.invoke(app, [*args, "--t-max", "5"])
    assert res.exit_code == 0 and "t to 5 of 40 s" in out.read_text()
    res = runner.invoke(app, [*args, "--whole", "--t-max", "5"])
    assert res.exit_code == 2 and "choose one" in res.output


def test_tuning_figure_names_objective_and_parameter_with_units(tmp_path):
    from fcomp.report.tune_plot import tuning_figure

    out = tuning_figure(RESULTS / "studies" / "tune" / "projection-table3-iae.parquet",
                        tmp_path / "t.svg")
    svg = out.read_text()
    assert "table3: IAE, integral of |r - x| [m s] against predictor.N (derivative filter " \
        "[rad/s])" in svg


# --- --style paper ---------------------------------------------------------------------------

def _png_size(path: Path) -> tuple[int, int]:
    """Width and height in pixels, from the PNG's IHDR chunk."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR"
    return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")


def test_paper_style_is_a_column_wide_at_300_dpi(tmp_path):
    """A journal column is 3.5 in: 1050 pixels at 300 dpi, 252 pt of PDF page; the screen
    style stays 7.5 in at 110 dpi (825 pixels)."""
    args = ["plot", str(RESULTS / "table2"), "--metric", "settling_time", "--x",
            "measurement.delay", "--hue", "case"]
    res = runner.invoke(app, [*args, "--out", str(tmp_path / "screen.png")])
    assert res.exit_code == 0, res.output
    assert _png_size(tmp_path / "screen.png")[0] == 825
    res = runner.invoke(app, [*args, "--out", str(tmp_path / "paper.png"), "--style", "paper"])
    assert res.exit_code == 0, res.output
    width, height = _png_size(tmp_path / "paper.png")
    assert width == 1050 and 1.25 * 300 <= height <= 9 * 300
    res = runner.invoke(app, [*args, "--out", str(tmp_path / "paper.pdf"), "--style", "paper"])
    assert res.exit_code == 0, res.output
    box = (tmp_path / "paper.pdf").read_bytes().split(b"/MediaBox [", 1)[1].split(b"]")[0]
    assert float(box.split()[2]) == 252.0  # 3.5 in x 72 pt
    res = runner.invoke(app, [*args, "--style", "poster"])
    assert res.exit_code == 2 and "poster" in res.output


def test_paper_style_fonts_and_one_legend_under_the_axes():
    """Every text between 6 pt (the least journals print) and 8 pt (a caption's size), the
    legend entries of every panel gathered once under them."""
    from matplotlib.text import Text

    from fcomp.report.figstyle import apply
    from fcomp.report.sweep_plot import build_metric_figure, read_metrics

    df, meta, _ = read_metrics(RESULTS / "table2")
    fig = apply(build_metric_figure(df, meta, "settling_time", "measurement.delay", "case"),
                "paper")
    assert tuple(fig.get_size_inches())[0] == 3.5
    sizes = {t.get_fontsize() for t in fig.findobj(Text) if t.get_text()}
    assert min(sizes) >= 6.0 and max(sizes) <= 8.0, sizes
    assert len(fig.legends) == 1 and not any(ax.get_legend() for ax in fig.axes)
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    # a line per row of Table 2: 2 without an observer, 6 predictors x k = 1, 5
    assert len(labels) == len(set(labels)) == 2 + 6 * 2


def test_run_plot_and_show_take_the_paper_style(tmp_path, small_config):
    out = tmp_path / "run.png"
    res = runner.invoke(app, ["run", "--set", "solver.horizon=2", "--plot", str(out),
                              "--style", "paper"])
    assert res.exit_code == 0, res.output
    width, height = _png_size(out)
    assert width == 1050 and height >= 4 * 1.25 * 300  # four panels of at least 1.25 in
    res = runner.invoke(app, ["run", "--set", "solver.horizon=2", "--style", "paper"])
    assert res.exit_code == 2 and "--style: shapes the figure of --plot" in res.output
    res = runner.invoke(app, ["sweep", str(small_config), "--out", str(tmp_path), "-q",
                              "--only", "case=exact"])
    assert res.exit_code == 0, res.output
    res = runner.invoke(app, ["show", str(tmp_path / "small"), "--only", "observer.k=5",
                              "--out", str(tmp_path / "show.png"), "--style", "paper"])
    assert res.exit_code == 0, res.output
    assert _png_size(tmp_path / "show.png")[0] == 1050
