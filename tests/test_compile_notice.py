"""Every compile is announced: once per kernel and process, on stderr, with an estimate;
the plain progress keeps printing while a kernel compiles, and its estimate of the time
left leaves the compile out."""

from __future__ import annotations

import importlib
import io
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from fcomp.experiment import config
from fcomp.cli import app
from fcomp.sweep.console import SweepProgress

sim = importlib.import_module("fcomp.sim.simulate")
QUICK = {"solver.horizon": 0.05, "solver.step": 1e-3, "measurement.delay": 0.0}


@pytest.fixture
def uncached(monkeypatch):
    """As if numba's cache held no kernel and none had been looked at in this process (the
    kernels are in fact loaded: nothing compiles, only the notice is tested)."""
    import fcomp.sim.jit

    monkeypatch.setattr(sim, "_checked", set())
    monkeypatch.setattr(fcomp.sim.jit, "in_cache", lambda dispatcher, args: False)
    monkeypatch.setattr(sim, "compile_notice", sim._print_notice)


def test_a_library_call_that_compiles_says_so_once(uncached, capsys):
    sim.simulate(QUICK)
    sim.simulate(QUICK)
    sim.simulate({**QUICK, "solver.method": "rk4_lugre_exp"})  # the same kernel as rk4
    lines = capsys.readouterr().err.splitlines()
    estimate = sim.COMPILE_ESTIMATE_S["rk4"]
    assert lines == [f"fcomp: compiling the rk4 kernel for this machine, about {estimate:.0f} s "
                     "(once: later runs load it from numba's cache)"]


def test_a_kernel_in_the_cache_is_not_announced(monkeypatch, capsys):
    import fcomp.sim.jit

    monkeypatch.setattr(sim, "_checked", set())
    monkeypatch.setattr(fcomp.sim.jit, "in_cache", lambda dispatcher, args: True)
    sim.simulate(QUICK)
    assert capsys.readouterr().err == ""


def test_fcomp_run_announces_the_compile(uncached):
    res = CliRunner().invoke(app, ["run", "--set", "solver.horizon=0.05",
                                   "--set", "solver.step=1e-3"])
    assert res.exit_code == 0, res.output
    assert res.output.count("fcomp: compiling the rk4 kernel") == 1


def test_plain_progress_keeps_printing_while_compiling(small_config):
    from fcomp.sim.warm import COMPILING

    stream = io.StringIO()
    with SweepProgress(config.load(small_config), "plain", stream=stream, every=0.05) as shown:
        assert sim.compile_notice == shown.compiled  # taken over while shown
        shown.update(0, 10, None)
        sim.compile_notice("start", "rk4_events", 65.0)
        shown.notify(COMPILING)  # the runner's own notice: said already
        time.sleep(0.4)
        sim.compile_notice("end", "rk4_events", 0.4)
    assert sim.compile_notice is not shown.compiled  # given back
    lines = stream.getvalue().splitlines()
    assert lines[0] == "sweep: 0/10 runs done, 0 failed, 0s elapsed, about ? left"
    estimate = sim.COMPILE_ESTIMATE_S["rk4_events"]  # the message's, not the one passed
    assert lines[1].startswith("fcomp: compiling the rk4_events kernel for this machine, "
                               f"about {estimate:.0f} s")
    ticks = [line for line in lines[2:] if line.endswith("elapsed, compiling the kernel")]
    assert len(ticks) >= 3 and COMPILING not in lines


def test_the_estimate_leaves_the_compile_out(small_config):
    shown = SweepProgress(config.load(small_config), "plain")
    shown.compile_s = 90.0
    # 100 s elapsed, 90 of them compiling: 5 runs in 10 s, 5 more take 10 s
    assert shown.plain_line(5, 10, 100.0) == ("sweep: 5/10 runs done, 0 failed, 1m40s "
                                              "elapsed, about 10s left")


def test_quiet_progress_says_nothing_of_compiling(small_config):
    before = sim.compile_notice
    with SweepProgress(config.load(small_config), "off"):
        assert sim.compile_notice is before


def test_the_install_step_says_compiling_only_for_what_it_compiles(monkeypatch, capsys):
    """python -m fcomp.sim.warm: nothing compiles when the cache holds both kernels, and then
    it says so instead of 'compiling' (issue 23)."""
    import fcomp.sim.warm

    monkeypatch.setattr(fcomp.sim.warm, "cached", lambda method: True)
    fcomp.sim.warm.main()
    assert capsys.readouterr().out == ("fcomp: kernels already compiled for this machine "
                                       "(numba's cache)\n")


def test_a_change_to_a_block_the_kernel_calls_changes_its_cache_key(tmp_path):
    """numba keys a cached kernel by its own file only; fcomp's key also holds the text of
    every kernel source (fcomp.sim.jit.sources_digest), so that editing a block
    (fcomp/sim/blocks/friction.py) or a code (fcomp/model/registry.py) compiles the kernels
    again instead of loading the old law."""
    import shutil

    from fcomp.sim import jit, kernel

    package = Path(jit.__file__).resolve().parents[1]
    for folder in ("sim", "model", "report"):
        shutil.copytree(package / folder, tmp_path / folder,
                        ignore=shutil.ignore_patterns("__pycache__"))
    before = jit.sources_digest(tmp_path)
    report = tmp_path / "report" / "tables.py"
    report.write_text(report.read_text() + "\n# not a kernel source\n")
    assert jit.sources_digest.__wrapped__(tmp_path) == before
    block = tmp_path / "sim" / "blocks" / "friction.py"
    block.write_text(block.read_text() + "\n# a changed law\n")
    assert jit.sources_digest.__wrapped__(tmp_path) != before
    sim.simulate(QUICK)  # the rk4 kernel loaded (or compiled) in this process
    dispatcher = kernel.simulate_kernel
    key = dispatcher._cache._index_key(dispatcher.signatures[0], dispatcher.targetctx.codegen())
    assert key[-1] == jit.sources_digest()


def test_the_digest_covers_every_module_the_kernels_compile_from():
    """Each fcomp module that a kernel, a block or packing.py imports, directly or through
    others (fcomp.model.declared, say, which chooses the declarations the blocks compile),
    is in the digest (fcomp.sim.jit.KERNEL_SOURCES), but for fcomp.model.params, which
    only packing's Python side reads (the kernel's parameter types are its signature,
    which numba keys), and what only it imports."""
    import grimp

    from fcomp.sim import jit

    graph = grimp.build_graph("fcomp", include_external_packages=False)
    compiled = {"fcomp.sim.kernel", "fcomp.sim.events", "fcomp.sim.packing",
                *(m for m in graph.modules if m.startswith("fcomp.sim.blocks."))}
    imported: set[str] = set()
    todo = [n for m in compiled for n in graph.find_modules_directly_imported_by(m)]
    while todo:  # every module these import, through any chain that avoids params
        m = todo.pop()
        if m not in imported and m != "fcomp.model.params":
            imported.add(m)
            todo += graph.find_modules_directly_imported_by(m)
    # a package imported for what it gathers (fcomp.model.reference: the modules that
    # declare each reference and its laws) brings its modules' text into the kernels
    imported |= {m for m in graph.modules for n in imported - {"fcomp.model.params"}
                 if m.startswith(n + ".")}
    package = Path(jit.__file__).resolve().parents[1]
    digested = {p.relative_to(package.parent).with_suffix("").as_posix().replace("/", ".")
                .removesuffix(".__init__")  # a package is its __init__.py
                for pattern in jit.KERNEL_SOURCES for p in package.glob(pattern)}
    assert (compiled | imported) - {"fcomp.model.params", "fcomp.sim.blocks"} <= digested
