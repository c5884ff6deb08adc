"""Every example in README.md and docs/*.md runs as written and shows what it claims.

An example is a fenced block:

- ```pycon: a doctest (``>>>`` lines and the output they print), run with doctest's checker
  (``...`` matches anything);
- ```console: ``$ command`` lines, each followed by the output it prints (stdout and
  stderr as a terminal shows them, the progress lines that a terminal draws as a transient
  bar left out); a command with no output shown must only succeed.

The blocks of one kind in one file run in order, in a fresh directory that holds the
checkout's configs/ and docs/ and a copy of the committed results' tables, so that a later block may read what an earlier one wrote
(a Python example does not rely on a console one). Set-up instructions that a test cannot
run (``make``, ``pip install``, a Dask scheduler on other machines) are fenced as ```sh and
not run. The console examples run whole sweeps: slow.
"""

from __future__ import annotations

import doctest
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
FENCE = re.compile(r"^```(\w+)\n(.*?)^```$", re.S | re.M)
PROGRESS = re.compile(r"^sweep: \d+/\d+ runs done")
CHECKER = doctest.OutputChecker()
FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE


def blocks(path: Path) -> list[tuple[str, str]]:
    """(language, text) of every fenced block of a Markdown file."""
    return [(m.group(1), m.group(2)) for m in FENCE.finditer(path.read_text())]


def commands(text: str) -> list[tuple[str, str]]:
    """(command, expected output) of each ``$`` line of a console block."""
    out: list[tuple[str, list[str]]] = []
    for line in text.splitlines():
        if line.startswith("$ "):
            out.append((line[2:], []))
        elif out:
            out[-1][1].append(line)
    return [(cmd, "\n".join(lines).strip() + "\n" if any(lines) else "") for cmd, lines in out]


@pytest.fixture
def sandbox(tmp_path: Path) -> Path:
    """A directory with the checkout's configs/ and docs/ and a copy of the committed
    results' tables (examples may write there)."""
    for name in ("configs", "docs"):
        (tmp_path / name).symlink_to(ROOT / name)
    for table in (ROOT / "results").glob("*/*.parquet"):
        target = tmp_path / "results" / table.parent.name / table.name
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(table, target)
    return tmp_path


def _run_console(text: str, cwd: Path) -> None:
    for cmd, expected in commands(text):
        argv = shlex.split(cmd, comments=True)
        assert argv[0] in ("fcomp", "python"), f"not an fcomp example: {cmd}"
        argv = [sys.executable, "-m", "fcomp", *argv[1:]] if argv[0] == "fcomp" else \
            [sys.executable, *argv[1:]]
        res = subprocess.run(argv, cwd=cwd, capture_output=True, text=True, timeout=900,
                             env={**os.environ, "COLUMNS": "100"})
        shown = "".join(line + "\n" for line in (res.stdout + res.stderr).splitlines()
                        if not PROGRESS.match(line))
        assert res.returncode == 0, f"$ {cmd}\n{shown}"
        if expected:
            assert CHECKER.check_output(expected, shown, FLAGS), \
                f"$ {cmd}\nexpected:\n{expected}\ngot:\n{shown}"


def _run_pycon(text: str, cwd: Path, name: str) -> None:
    test = doctest.DocTestParser().get_doctest(text, {}, name, name, 0)
    runner = doctest.DocTestRunner(optionflags=FLAGS)
    old = Path.cwd()
    os.chdir(cwd)
    try:
        runner.run(test)
    finally:
        os.chdir(old)
    assert runner.failures == 0, f"{name}: {runner.failures} doctest failures (see above)"


def _ids(paths: list[Path]) -> list[str]:
    return [p.relative_to(ROOT).as_posix() for p in paths]


def test_examples_are_fenced_as_runnable_or_as_instructions():
    """No example hides in an indented block or an unknown fence: it would never run."""
    for path in DOCS:
        langs = {lang for lang, _ in blocks(path)}
        assert langs <= {"pycon", "console", "sh", "toml", "text"}, (path, langs)
        for lang, text in blocks(path):
            if lang == "console":
                assert commands(text), (path, text[:60])
            if lang == "sh":
                assert all(line.split()[0] in {"make", "pip", "dask", "export", "#", "git",
                                               "python"}
                           for line in text.splitlines() if line.strip()), (path, text)


PYCON = [p for p in DOCS if any(lang == "pycon" for lang, _ in blocks(p))]
CONSOLE = [p for p in DOCS if any(lang == "console" for lang, _ in blocks(p))]


@pytest.mark.parametrize("path", PYCON, ids=_ids(PYCON))
def test_python_examples(path, sandbox):
    for lang, text in blocks(path):
        if lang == "pycon":
            _run_pycon(text, sandbox, path.name)


def _git(cwd: Path, *args: str) -> str:
    return subprocess.run(["git", "-c", "user.name=fcomp", "-c", "user.email=fcomp@example.org",
                           *args], cwd=cwd, capture_output=True, text=True, check=True).stdout


@pytest.mark.slow
@pytest.mark.parametrize("path", CONSOLE, ids=_ids(CONSOLE))
def test_command_line_examples(path, sandbox):
    """... and leave a checkout as it was: the sandbox is a git repository with the
    checkout's .gitignore and the committed tables, clean after every example."""
    shutil.copyfile(ROOT / ".gitignore", sandbox / ".gitignore")
    _git(sandbox, "init", "-q")
    _git(sandbox, "add", "-A")
    _git(sandbox, "commit", "-q", "-m", "committed results")
    for lang, text in blocks(path):
        if lang == "console":
            _run_console(text, sandbox)
    assert _git(sandbox, "status", "--porcelain") == "", f"{path.name}'s examples changed it"


# --- numbers in the prose, against the files that hold them -------------------------------

README = ROOT / "README.md"
COMMITTED = ROOT / "results"


def _committed(name: str):
    import pandas as pd

    return pd.read_parquet(COMMITTED / name / "metrics.parquet")


def test_readme_library_example_prints_the_committed_table_cell():
    """The library example (which test_python_examples runs) names a cell of a paper table
    and prints its settling time: the committed metrics.parquet holds that value."""
    text = next(t for lang, t in blocks(README) if lang == "pycon" and "single(" in t)
    call = re.search(r'single\("(\w+)", \{"observer\.k": (\d+), "measurement\.delay": '
                     r'([\d.]+)\},\s*\.\.\.\s*case="(\w+)"\)', text)
    shown = re.search(r"\('ok', ([\d.]+)\)", text)
    assert call and shown, text
    name, k, delay, case = call[1], int(call[2]), float(call[3]), call[4]
    df = _committed(name)
    cell = df[(df["case"] == case) & (df["observer.k"] == k)
              & ((df["measurement.delay"] - delay).abs() < 1e-12)]
    assert len(cell) == 1
    decimals = len(shown[1].split(".")[1])
    assert round(float(cell["settling_time"].iloc[0]), decimals) == float(shown[1])
    assert float(cell["metrics.settle_band"].iloc[0]) == 0.01  # the tables' band, not 2 %
    prose = README.read_text()
    assert f"{float(shown[1]):.{decimals}f} s is the cell of the committed" in prose


def test_reproduction_counts_are_those_of_the_committed_results():
    """README's and docs/reproduction.md's counts against results/: cells with one value
    under the conditioning check, those within tolerance (per metric), the cells with no
    single value and how many of them hold the paper's value, and the runs without one."""
    from fcomp.report.reproduce import paper_cells
    from fcomp.sweep.store import read_table

    metrics = ("rise_time", "settling_time", "steady_state")
    cells = paper_cells(COMMITTED)
    counts = {}
    for name, c in cells.items():
        single, ill = c[c["conditioned"] != False], c[c["conditioned"] == False]  # noqa: E712
        counts[name] = {
            "single": len(single), "within": int(single["within"].sum()),
            "per_metric": tuple((int(single[single["metric"] == m]["within"].sum()),
                                 int((single["metric"] == m).sum())) for m in metrics),
            "ill": len(ill), "in_range": int(ill["in_range"].sum()),
        }
    readme = README.read_text()
    m = re.search(r"(\d+) of Table 2's (\d+) cells with one value and (\d+) of Table 3's "
                  r"(\d+) are\s+within", readme)
    assert m, "README: the reproduction's counts"
    assert tuple(map(int, m.groups())) == (counts["table2"]["within"], counts["table2"]["single"],
                                           counts["table3"]["within"], counts["table3"]["single"])
    m = re.search(r"(\d+) and (\d+) cells have no\s+single value", readme)
    assert m and (int(m[1]), int(m[2])) == (counts["table2"]["ill"], counts["table3"]["ill"])
    summary = (ROOT / "docs" / "reproduction.md").read_text()
    for table, label in (("table2", "Table 2 (Coulomb)"), ("table3", "Table 3 (LuGre)")):
        n = counts[table]
        row = re.search(rf"^\| {re.escape(label)} \| (\d+) / 126 \| \*\*(\d+) / (\d+)\*\* "
                        r"\| (\d+) / (\d+) \| (\d+) / (\d+) \| (\d+) / (\d+) \| (\d+) "
                        r"\| (\d+) / (\d+) \|$", summary, re.M)
        assert row, label
        got = tuple(map(int, row.groups()))
        assert got[:3] == (n["single"], n["within"], n["single"]), label
        assert got[3:9] == tuple(x for pair in n["per_metric"] for x in pair), label
        assert got[9:] == (n["ill"], n["in_range"], n["ill"]), label
    runs = {t: read_table(COMMITTED / t / "metrics.parquet")[0] for t in ("table2", "table3")}
    ill_runs = {t: int((df["conditioned"] == False).sum()) for t, df in runs.items()}  # noqa: E712
    m = re.search(r"In Table 2, (\d+) of the\s+42 runs have no single value, in Table 3 (\d+)",
                  summary)
    assert m and (int(m[1]), int(m[2])) == (ill_runs["table2"], ill_runs["table3"])
    from fcomp.experiment.stepcheck import SUFFIX, STEP_TOLERANCE

    moved = {t: df[[m + SUFFIX for m in STEP_TOLERANCE]].abs().gt(
        pd.Series({m + SUFFIX: tol for m, tol in STEP_TOLERANCE.items()})).any(axis=1)
        for t, df in runs.items()}
    m = re.search(r"half-step runs move (\d+) of Table 2's\s+42 runs at the committed step "
                  r"and\s+none of Table 3's", summary)
    assert m and int(m[1]) == int(moved["table2"].sum()) and not moved["table3"].any()
    # and each of them has no single value
    assert not (moved["table2"] & (runs["table2"]["conditioned"] != False)).any()  # noqa: E712


def test_readme_interrupt_numbers_are_the_benchmark_file():
    """README's Ctrl-C figures against bench/results/interrupt_latency.json (written by
    python bench/interrupt_latency.py --dask)."""
    lat = json.loads((ROOT / "bench" / "results" / "interrupt_latency.json").read_text())
    text = " ".join(README.read_text().split())
    for name, label in (("run", "`fcomp run`"), ("sequential", "a sweep in one process"),
                        ("loky", "on two loky workers")):
        d = lat[name]
        assert (f"{label} {d['median_s']:.3f} s ({d['min_s']:.3f}-{d['max_s']:.3f})"
                in text), name
    d = lat["dask"]
    assert f"on a local Dask cluster {d['median_s']:.1f} s ({d['min_s']:.1f}-{d['max_s']:.1f})" \
        in text


def test_readme_speed_numbers_are_the_benchmark_file():
    """README's speed sentence against bench/results/bench.json and sweep_speed.json
    (written by make bench)."""
    bench = json.loads((ROOT / "bench" / "results" / "bench.json").read_text())
    sweeps = json.loads((ROOT / "bench" / "results" / "sweep_speed.json").read_text())["sweeps"]
    text = " ".join(README.read_text().split())
    kernel = {k["friction"]: k for k in bench["kernel"]}
    pure = {k["friction"]: k for k in bench["pure"]}
    pyc = next(k for k in bench["pycontrol"] if k["friction"] == "lugre")
    expected = {
        r"(\d+) ns per RK4 step with LuGre friction": round(kernel["lugre"]["fcomp"]["cpu"]),
        r"(\d+)x less than a plain Python loop": round(
            pure["lugre"]["python"]["cpu"] / pure["lugre"]["fcomp"]["cpu"]),
        r"(\d+)x less CPU than python-control": round(
            pyc["python-control"]["cpu_per_s"] / pyc["fcomp rk4 h=1e-5"]["cpu_per_s"]),
        r"the Table 3 sweep in ([\d.]+) s on 2 workers": round(
            sweeps["table3"]["median_2"], 1),
        r"or ([\d.]+) s with the exponential bristle step": round(
            sweeps["table3_exp"]["median_2"], 2),
    }
    for pattern, value in expected.items():
        m = re.search(pattern, text)
        assert m, pattern
        assert float(m[1]) == value, (pattern, value)


def test_readme_table3_size_is_the_config():
    from fcomp.experiment.config import load

    exp = load(ROOT / "configs" / "table3.toml")
    steps = exp.runs[0].params.solver.horizon / exp.runs[0].params.solver.step
    m = re.search(r"(\d+) LuGre runs of ([\d,]+) event-located steps",
                  " ".join(README.read_text().split()))
    assert m and int(m[1]) == len(exp.runs) and int(m[2].replace(",", "")) == round(steps)


def test_configs_md_csv_columns_are_the_report_header():
    from fcomp.report.tables import report

    header = report(COMMITTED / "table2", "csv", None).splitlines()[0].split(",")
    text = " ".join((ROOT / "docs" / "configs.md").read_text().split())
    listed = re.search(r"`--format csv` one line per cell \((.*?)\)\.", text)
    assert listed
    names: list[str] = []
    for name in listed[1].split(","):
        name = name.strip()
        names += ["case", "observer.k"] if name == "the row axes" else [name]  # table2's rows
    assert names == header


def test_toml_examples_are_valid():
    """Every TOML block parses; one with a ``name`` is a whole config and loads."""
    import tomllib

    from fcomp.experiment.config import from_dict

    for path in DOCS:
        for lang, text in blocks(path):
            if lang == "toml":
                raw = tomllib.loads(text)
                if "name" in raw:
                    assert from_dict(raw, where=path.name).runs


def test_simulate_help_lists_keys_units_statuses_and_an_example():
    """help(simulate): every key with its unit and allowed values (Table 1's M = 5 kg and
    T_d = 0.1 s among them), the statuses, the log's columns, and an example that runs."""
    import pydoc

    from fcomp import simulate

    text = pydoc.render_doc(simulate, renderer=pydoc.plaintext)
    for line in ("plant.M                   5 [kg]: number > 0",
                 "measurement.delay         0.1 [s]: number >= 0",
                 "friction.model            coulomb: none, coulomb, coulomb_viscous, lugre,"):
        assert line in text
    for status in ('"ok"', '"diverged"', '"chattering"', "KeyboardInterrupt"):
        assert status in text
    for column in ("t [s]", "x [m]", "u [N]", "a_hat [m/s^2]", "e_v [m/s]"):
        assert f"      {column}: " in text
    assert "metrics.settle_band" not in text.split("Keys (")[1]  # not simulate's
    test = doctest.DocTestParser().get_doctest(simulate.__doc__, {"simulate": simulate},
                                               "simulate", "simulate", 0)
    runner = doctest.DocTestRunner(optionflags=FLAGS)
    runner.run(test)
    assert runner.tries == 5 and runner.failures == 0


def test_reproduction_cause_counts_are_those_of_reproduction_cells_md():
    """docs/reproduction.md's table of causes against docs/reproduction-cells.md, which
    scripts/reproduction_cells.py writes from results/ (its cells per cause, and the cells
    outside tolerance and without a single value per table)."""
    cells = (ROOT / "docs" / "reproduction-cells.md").read_text()
    per_table = [dict((k, int(n)) for k, n in re.findall(r"([A-Z]) (\d+)", line))
                 for line in re.findall(r"^Cells per cause.*?: (.*)$", cells, re.M)]
    outside = [int(n) for n in re.findall(r"^## table\d: (\d+) of \d+ cells with one value",
                                          cells, re.M)]
    ill = [int(n) for n in re.findall(r"^### table\d: (\d+) cells with no single value",
                                      cells, re.M)]
    assert len(per_table) == len(outside) == len(ill) == 2
    summary = (ROOT / "docs" / "reproduction.md").read_text()
    m = re.search(r"Of the\s+(\d+) \+ (\d+) cells with one value outside tolerance", summary)
    assert m and [int(m[1]), int(m[2])] == outside
    for cause in "DFHBEGS":
        row = re.search(rf"^\| {cause} \| (\d+) \+ (\d+) \|", summary, re.M)
        assert row, cause
        assert [int(row[1]), int(row[2])] == [t.get(cause, 0) for t in per_table], cause
    m = re.search(r"The (\d+) \+ (\d+) cells with no single value are not in these counts",
                  summary)
    assert m and [int(m[1]), int(m[2])] == ill


def test_candidate_table_committed_row_is_the_committed_results():
    """docs/reproduction.md's whole-table comparison counts every cell by its run's own
    value (scripts/studies/candidates.py sweeps without the conditioning check): its
    'committed' row against results/, per table and metric."""
    from fcomp.model.paper import TOLERANCE
    from fcomp.report.reproduce import paper_cells

    cells = paper_cells(COMMITTED)
    own = {}
    for name, c in cells.items():
        ok = c["diff"].abs() <= c["metric"].map(TOLERANCE)
        own[name] = (int(ok.sum()), *(int(ok[c["metric"] == m].sum())
                                      for m in ("rise_time", "settling_time", "steady_state")))
    text = (ROOT / "docs" / "reproduction.md").read_text()
    row = re.search(r"^\| \*\*committed\*\* [^|]*\| \*\*(\d+)\*\* \((\d+)/(\d+)/(\d+)\) "
                    r"\| \*\*(\d+)\*\* \((\d+)/(\d+)/(\d+)\) \|", text, re.M)
    assert row
    got = tuple(map(int, row.groups()))
    assert got[:4] == own["table2"] and got[4:] == own["table3"]


def test_reproduction_step_table_is_the_step_halving_file():
    """docs/reproduction.md's decision-4 table against bench/results/step_halving.json:
    the runs agreeing at h and h/2, per table, method and step."""
    d = json.loads((ROOT / "bench" / "results" / "step_halving.json").read_text())
    text = (ROOT / "docs" / "reproduction.md").read_text()
    steps = [1e-3, 5e-4, 2.5e-4, 1e-4, 5e-5, 2.5e-5, 1.25e-5]
    for table in ("table2", "table3"):
        label = table.replace("table", "Table ")
        for method in {r["method"] for r in d["tables"][table]}:
            row = re.search(rf"^\| {label}, {method} \|(.*)\|$", text, re.M)
            assert row, (table, method)
            cells = [c.strip().strip("*").split(" / ")[0] for c in row[1].split("|")]
            for r in d["tables"][table]:
                if r["method"] != method:
                    continue
                i = min(range(len(steps)), key=lambda j: abs(steps[j] - r["h"]))
                assert cells[i] == str(r["agree"]), (table, method, r["h"], cells[i])


def test_performance_md_is_rendered_from_the_bench_results():
    """docs/performance.md is what ``python bench/run.py --render-only`` writes from the
    committed bench/results/*.json, so that none of its numbers is stale against the file
    that holds it (a benchmark rerun without the render, or an edit by hand, fails here)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("bench_run", ROOT / "bench" / "run.py")
    bench_run = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench_run)
    res = json.loads((ROOT / "bench" / "results" / "bench.json").read_text())
    assert bench_run.render(res) == (ROOT / "docs" / "performance.md").read_text()


def test_model_md_shows_dahls_module_as_it_is():
    """docs/model.md's example of a friction model is fcomp/model/friction/dahl.py, after its
    docstring, so that the page cannot drift from the module it shows."""
    section = (ROOT / "docs" / "model.md").read_text().split("## Adding a friction model")[1]
    shown = next(m.group(2) for m in FENCE.finditer(section) if "FrictionModel(" in m.group(2))
    module = (ROOT / "fcomp" / "model" / "friction" / "dahl.py").read_text()
    assert shown.strip() == module.split('"""', 2)[2].strip()
