"""The tools a researcher reaches for next to the tables: fcomp params (and its JSON Schema),
fcomp sweep --sweep, fcomp run --timeseries FILE.mat, CITATION.cff; each through the command
line (typer's CliRunner) and checked against values known apart from the code (Table 1,
the shipped configs' text, a file's content)."""

from __future__ import annotations

import json
import re
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from fcomp.cli import app
from fcomp.model.params import field_names

ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()


# --- fcomp params ------------------------------------------------------------------------

def test_params_lists_table_1_defaults_with_units():
    res = runner.invoke(app, ["params", "--width", "0"])  # no limit: a line each
    assert res.exit_code == 0, res.output
    rows = {line.split()[0]: line.split() for line in res.output.splitlines()[1:]}
    assert rows["plant.M"][1:4] == ["5", "kg", "number"]  # Table 1: M = 5 kg
    assert rows["measurement.delay"][1:3] == ["0.1", "s"]  # Table 1: T_d = 0.1 s
    assert rows["reference.w_pc"][1:3] == ["3", "rad/s"]  # Table 1: w_pc = 3 rad/s
    assert "lugre," in rows["friction.model"]
    assert list(rows) == field_names()  # every parameter, metric conventions included


def test_params_prefix_and_a_misspelled_one():
    res = runner.invoke(app, ["params", "observer.k", "--width", "120"])
    assert res.exit_code == 0
    assert [line.split()[0] for line in res.output.splitlines()] == ["name", "observer.k"]
    res = runner.invoke(app, ["params", "obsrver"])
    assert res.exit_code == 2
    assert res.output.count("\n") == 1 and "did you mean: observer" in res.output
    assert "Traceback" not in res.output


def test_params_fits_the_width():
    res = runner.invoke(app, ["params", "--width", "80"])
    assert res.exit_code == 0
    assert max(map(len, res.output.splitlines())) <= 80


def _config_keys(path: Path) -> tuple[set[str], set[str]]:
    """The parameter keys of a config's [base] and [cases] (dotted, as written), and its
    sweep axes."""
    raw = tomllib.loads(path.read_text())

    def flat(d, prefix=""):
        for k, v in d.items():
            if isinstance(v, dict):
                yield from flat(v, f"{prefix}{k}.")
            else:
                yield prefix + k
    keys = set(flat(raw.get("base", {})))
    for case in raw.get("cases", {}).values():
        keys |= set(flat(case))
    blocks = raw.get("sweep", [])
    axes = {a for b in ([blocks] if isinstance(blocks, dict) else blocks) for a in b}
    return keys, axes


def test_json_schema_describes_every_shipped_config():
    res = runner.invoke(app, ["params", "--json-schema"])
    assert res.exit_code == 0
    schema = json.loads(res.output)
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    props = schema["properties"]
    base = props["base"]["properties"]
    assert base["plant.M"]["default"] == 5.0 and base["plant.M"]["exclusiveMinimum"] == 0
    names, path = base["friction.model"]["anyOf"]  # a model's name, or a module path
    assert "lugre" in names["enum"] and re.fullmatch(path["pattern"], "mymodels.dahl")
    assert base["friction"]["properties"]["model"] == base["friction.model"]  # [base.friction]
    block = props["sweep"]["anyOf"][0]["items"]["properties"]
    configs = sorted((ROOT / "configs").rglob("*.toml"))
    assert len(configs) >= 9
    for path in configs:
        keys, axes = _config_keys(path)
        assert keys <= set(base), (path.name, keys - set(base))
        assert axes <= set(block), (path.name, axes - set(block))
        assert set(tomllib.loads(path.read_text())) <= set(props), path.name
    assert props["base"]["additionalProperties"] is False  # a misspelled key is flagged


def test_json_schema_takes_no_prefix():
    res = runner.invoke(app, ["params", "observer", "--json-schema"])
    assert res.exit_code == 2 and "--json-schema" in res.output


# --- fcomp sweep --sweep -----------------------------------------------------------------

def test_sweep_replaces_an_axis_where_it_is(tmp_path):
    """Table 3 with k = 1, 3, 5: its 2 rows without an observer x 3 delays, and 3 gains x 6
    predictors x 3 delays (configs/table3.toml)."""
    res = runner.invoke(app, ["sweep", "table3", "--sweep", "observer.k=1,3,5", "--dry-run",
                              "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    assert res.output.startswith(f"table3: {2 * 3 + 3 * 6 * 3} runs;")


def test_sweep_adds_an_axis_and_runs_it(small_config, tmp_path):
    """A new axis multiplies only the runs it acts in (N: not the exact predictor's, nor the
    row without an observer), joins the table's rows, and the stored config says so."""
    import pandas as pd
    import pyarrow.parquet as pq

    from fcomp.report.sweep_plot import sweep_axes

    out = tmp_path / "res"
    res = runner.invoke(app, ["sweep", str(small_config), "--out", str(out), "-q",
                              "--sweep", "predictor.N=3,30", "--sweep", "measurement.delay=0.1"])
    assert res.exit_code == 0, res.output
    # no_friction: 1 delay; exact: 2 k x 1 delay; pade1: 2 k x 1 delay x 2 N
    assert "7 runs: 7 ran" in res.output
    df = pd.read_parquet(out / "small" / "metrics.parquet")
    assert set(df["measurement.delay"]) == {0.1}
    pade1 = df[df["case"] == "pade1"]
    assert sorted(pade1["predictor.N"]) == [3.0, 3.0, 30.0, 30.0]
    assert df[df["case"] == "exact"]["predictor.N"].isna().all()  # does not act there
    meta = json.loads(pq.read_schema(out / "small" / "metrics.parquet").metadata[b"fcomp"])
    raw = tomllib.loads(meta["config"])
    assert "predictor.N" in sweep_axes(meta)
    assert raw["table"]["rows"] == ["case", "observer.k", "predictor.N"]
    assert "override" not in raw  # its only block set predictor.N: --sweep has the last word


@pytest.mark.parametrize("item, needle", [
    ("observr.k=1", "did you mean: observer.k"),
    ("case=pade1", "--only case=NAME"),
    ("observer.k=", "comma-separated"),
    ("plant.x0", "expected key=v1,v2"),
    ("observer.k=-1,2", "observer.k: input should be greater than or equal to 0"),
])
def test_sweep_errors_are_one_line(small_config, tmp_path, item, needle):
    res = runner.invoke(app, ["sweep", str(small_config), "--dry-run", "--out", str(tmp_path),
                              "--sweep", item])
    assert res.exit_code == 2, res.output
    assert needle in res.output and res.output.count("\n") == 1 and "Traceback" not in res.output


# --- fcomp run --timeseries FILE.mat -------------------------------------------------------

def test_run_timeseries_mat_for_matlab(tmp_path):
    from scipy.io import loadmat

    path = tmp_path / "run.mat"
    res = runner.invoke(app, ["run", "--set", "solver.horizon=2", "--set", "solver.step=1e-3",
                              "--timeseries", str(path)])
    assert res.exit_code == 0, res.output
    mat = loadmat(path, simplify_cells=True)
    t = mat["t"]
    assert t.shape == (2001,) and t[0] == 0.0 and abs(t[-1] - 2.0) < 1e-12  # 1 ms log
    assert set(mat["r"]) == {1.0}  # the unit step from t = 0 (Table 1's reference)
    assert mat["x"][0] == 0.0  # plant.x0
    assert mat["fcomp"]["units"]["x"] == "m" and mat["fcomp"]["units"]["u"] == "N"
    meta = json.loads(mat["fcomp"]["meta"])
    assert meta["params"]["solver"]["horizon"] == 2.0
    assert meta["provenance"]["fcomp"]
    res = runner.invoke(app, ["info", str(path)])  # fcomp info reads it too
    assert res.exit_code == 0, res.output
    assert "samples 2001, t = 0 to 2 s" in " ".join(res.output.split())


def test_run_timeseries_parquet_has_units_and_an_unknown_suffix_is_refused(tmp_path):
    import pyarrow.parquet as pq

    path = tmp_path / "run.parquet"
    res = runner.invoke(app, ["run", "--set", "solver.horizon=1", "--set", "solver.step=1e-3",
                              "--timeseries", str(path)])
    assert res.exit_code == 0, res.output
    schema = pq.read_schema(path)
    assert schema.field("v").metadata[b"unit"] == b"m/s"
    assert schema.field("t").metadata[b"unit"] == b"s"
    res = runner.invoke(app, ["run", "--timeseries", str(tmp_path / "run.xlsx")])
    assert res.exit_code == 2 and ".parquet, .csv, .mat" in res.output


# --- CITATION.cff --------------------------------------------------------------------------

PAPER_TITLE = "Adaptive friction compensations for mechanical systems with measurement delay"


def test_citation_cites_fcomp_and_the_paper_by_its_title():
    import re

    text = (ROOT / "CITATION.cff").read_text()
    assert text.startswith("cff-version: 1.2.0\n")
    version = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    assert re.findall(r"^\s*version: (\S+)$", text, re.M) == [version, version]
    assert f'title: "{PAPER_TITLE}"' in text and "type: article" in text
    assert f'"{PAPER_TITLE}"' in " ".join((ROOT / "README.md").read_text().split())


# --- fcomp info FILE ---------------------------------------------------------------------

def _info(path, width="0"):
    return runner.invoke(app, ["info", str(path), "--width", width])


def test_info_says_what_a_result_file_is_and_what_made_it(small_config, tmp_path):
    """The small config: 2 + 2 x 2 x 2 = 10 runs (tests/conftest.py); its table has 3 rows
    (no_friction; exact and pade1 at k = 1 and 5 would be 5: rows are case by observer.k)."""
    from importlib import metadata

    import pandas as pd

    out = tmp_path / "res"
    res = runner.invoke(app, ["sweep", str(small_config), "--out", str(out), "-q",
                              "--timeseries"])
    assert res.exit_code == 0, res.output
    res = _info(out / "small" / "metrics.parquet")
    assert res.exit_code == 0, res.output
    lines = res.output.splitlines()
    assert lines[0] == f"{out / 'small' / 'metrics.parquet'}: a sweep's metrics, one row per run " \
                       "(fcomp sweep)"
    rows = {line.split()[0]: line.split(None, 1)[1] for line in lines[1:]}
    assert rows["config"] == "small (the paper's Table 2)"
    assert rows["runs"] == "10 (10 ok)"  # every run of the config
    assert rows["columns"].split(":")[0] == str(len(pd.read_parquet(
        out / "small" / "metrics.parquet").columns))
    assert "observer (g, k," in rows["columns"] and "measurement (delay," in rows["columns"]
    assert rows["scipy"] == metadata.version("scipy")
    assert rows["pyarrow"] == metadata.version("pyarrow")
    assert "not recorded" not in rows
    res = _info(out / "small" / "table.parquet")
    assert res.exit_code == 0 and "a sweep's table in the paper's layout" in res.output
    assert "rows 5 (case, observer.k by measurement.delay)" in " ".join(res.output.split())
    series = next((out / "small" / "timeseries").glob("*.parquet"))
    res = _info(series)
    assert res.exit_code == 0 and "a run's time series" in res.output
    assert "samples 4001, t = 0 to 4 s" in " ".join(res.output.split())  # 4 s at 1 ms


def test_info_of_committed_results_that_predate_the_record():
    """results/table3 was swept before the record named the OS and CPU; the committed
    tuning results before tuned.parquet had a record: each says so rather than guessing."""
    res = _info(ROOT / "results" / "table3" / "metrics.parquet")
    assert res.exit_code == 0, res.output
    assert "runs 42 (42 ok)" in " ".join(res.output.split())  # Table 3: 14 rows x 3 delays
    assert "(the paper's Table 3)" in res.output
    res = _info(ROOT / "results" / "studies" / "tune" / "printed-table3-iae.parquet", "100")
    assert res.exit_code == 0, res.output
    assert "a tuning result, one row per cell (fcomp tune)" in " ".join(res.output.split())
    assert "search predictor.N in [0.1, 1000] (log), objective iae" in " ".join(res.output.split())
    assert "provenance  none recorded" in res.output
    assert max(map(len, res.output.splitlines())) <= 100


def test_info_refuses_a_file_that_is_not_fcomps_in_one_line(tmp_path):
    import pandas as pd

    pd.DataFrame({"a": [1.0]}).to_parquet(tmp_path / "other.parquet")
    (tmp_path / "notes.txt").write_text("not a table\n")
    (tmp_path / "responses").mkdir()
    pd.DataFrame({"x": [1.0]}).to_parquet(tmp_path / "responses" / "abc.parquet")
    for path, needle in [(tmp_path / "other.parquet", "not an fcomp result"),
                         (tmp_path / "notes.txt", "not a readable Parquet file"),
                         (tmp_path / "missing.parquet", "no such file"),
                         (tmp_path, "a directory"),
                         (tmp_path / "responses" / "abc.parquet", "not a result file")]:
        res = _info(path)
        assert res.exit_code == 2, (path, res.output)
        assert res.output.count("\n") == 1 and needle in res.output, res.output
        assert res.output.startswith(f"fcomp: {path}") and "Traceback" not in res.output


# --- fcomp show RESULTS/NAME ---------------------------------------------------------------

@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    """The small config swept twice: with the default responses (and the time series of
    the pade1 runs), and with --no-responses."""
    from conftest import SMALL

    root = tmp_path_factory.mktemp("show")
    path = root / "small.toml"
    path.write_text(SMALL)
    for args in (["--out", str(root / "kept")],
                 ["--out", str(root / "kept"), "--only", "case=pade1", "--timeseries"],
                 ["--out", str(root / "none"), "--no-responses"]):
        res = runner.invoke(app, ["sweep", str(path), "-q", *args])
        assert res.exit_code == 0, res.output
    return root


def test_show_overlays_the_stored_responses_without_simulating(swept, tmp_path, monkeypatch):
    import sys

    from fcomp.sweep import store
    from fcomp.report.show import build_show_figure

    def no_simulation(*args, **kwargs):
        raise AssertionError("fcomp show simulated")

    monkeypatch.setattr(sys.modules["fcomp.sim.simulate"], "simulate", no_simulation)
    monkeypatch.setattr("fcomp.sweep.task.simulate", no_simulation)
    target = swept / "kept" / "small"
    out = tmp_path / "exact.png"
    res = runner.invoke(app, ["show", str(target), "--only", "case=exact", "--only",
                              "observer.k=5", "--signals", "x,e", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert res.output == f"wrote {out}\n" and out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    fig = build_show_figure(target, {"case": ["exact"], "observer.k": [5]}, ("x", "e"),
                            t_max=4.0)
    x_panel, e_panel = fig.axes[:2]
    assert x_panel.get_ylabel() == "x [m]" and e_panel.get_ylabel() == "e [m/s^2]"
    # the two delays of the small config, and the reference
    assert [line.get_label() for line in x_panel.lines] == ["T_d = 0.1", "T_d = 0.2",
                                                           "reference r"]
    df = pd.read_parquet(target / "metrics.parquet")
    hashes = df[(df["case"] == "exact") & (df["observer.k"] == 5)]["run_hash"]
    for line, h in zip(x_panel.lines, hashes):
        response = store.read_response(target, h)
        np.testing.assert_array_equal(line.get_ydata(), response["x"][response["t"] <= 4.0])
        assert line.get_ydata()[0] == 0.0  # plant.x0 = 0
    assert set(x_panel.lines[-1].get_ydata()) == {1.0}  # the unit step of Table 1
    assert fig._suptitle.get_text().endswith("exactly known v(t), k = 5")  # paper.CASE_LABELS


def test_show_reads_every_signal_of_a_kept_time_series(swept, tmp_path):
    from fcomp.report.show import build_show_figure

    target = swept / "kept" / "small"
    fig = build_show_figure(target, {"case": ["pade1"]}, ("x", "u", "a_hat"))
    assert [ax.get_ylabel() for ax in fig.axes[:3]] == ["x [m]", "u [N]", "a_hat [m/s^2]"]
    assert len(fig.axes[1].lines) == 4  # pade1: k = 1, 5 x T_d = 0.1, 0.2
    assert all(line.get_ydata()[0] == 0.0 for line in fig.axes[2].lines)  # observer.a_hat0
    res = runner.invoke(app, ["show", str(target), "--only", "case=pade1", "--signals",
                              "u,a_hat", "--out", str(tmp_path / "u.png")])
    assert res.exit_code == 0, res.output


@pytest.mark.parametrize("args, needle", [
    (["--only", "case=exact", "--signals", "u"], "fcomp sweep --timeseries keeps every signal"),
    (["--signals", "a_hatt"], "unknown signal 'a_hatt' (did you mean: a_hat"),
    (["--only", "case=heun"], "values of case: no_friction, exact, pade1"),
    (["--out", "fig.jpg"], "allowed: .png, .pdf, .svg"),
])
def test_show_errors_are_one_line(swept, args, needle):
    res = runner.invoke(app, ["show", str(swept / "kept" / "small"), *args])
    assert res.exit_code == 2, res.output
    assert needle in res.output and res.output.count("\n") == 1 and "Traceback" not in res.output


def test_show_says_when_no_response_was_kept(swept, monkeypatch):
    res = runner.invoke(app, ["show", str(swept / "none" / "small"), "--only", "case=exact"])
    assert res.exit_code == 2 and res.output.count("\n") == 1
    assert "no stored response of the 4 selected runs" in res.output
    assert "--no-responses" in res.output
    monkeypatch.setattr("fcomp.report.show.MAX_RUNS", 3)
    res = runner.invoke(app, ["show", str(swept / "kept" / "small")])
    assert res.exit_code == 2 and "the selection holds 10 runs; at most 3" in res.output
