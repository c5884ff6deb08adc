"""A friction model from a module outside the package, named in a config by its module path
(fcomp.model.friction.outside; its laws reach the kernels as one C callback, fcomp.sim.packing.
outside_law).

The module is fcomp/model/friction/dahl.py itself, copied into a package of its own in a
temporary folder. Oracles: the built-in Dahl model, which tests/test_dahl.py checks against
its equation and closed form (the same law through a callback must give the same bits: no
fast-math, the same operations in the same order); numba's own cache counters for "compiled
once and cached"; and the user-error rule (one line, exit 2, nothing written).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import uuid
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from fcomp import ParameterError, make_params, simulate
from fcomp.cli import app
from fcomp.model.params import run_hash
from fcomp.model.relevance import unused

from test_faults import one_line

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "fcomp_test_outside"  # a name no other test imports
DAHL = f"{PACKAGE}.dahl"
BASE = {"observer.k": 1.0, "measurement.delay": 0.1, "predictor.name": "pade1",
        "friction.Fc": 4.0, "friction.sigma0": 1e5, "solver.horizon": 1.0}


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    """A folder on sys.path holding the package with dahl.py, as a user would place it."""
    root = tmp_path_factory.mktemp("outside")
    package = root / PACKAGE
    package.mkdir()
    (package / "__init__.py").write_text("")
    shutil.copy(ROOT / "fcomp" / "model" / "friction" / "dahl.py", package / "dahl.py")
    (package / "broken.py").write_text('raise RuntimeError("broken on import")\n')
    (package / "no_model.py").write_text("MODEL = 3\n")
    (package / "no_slide.py").write_text(
        "from fcomp.model.friction._spec import FrictionModel\n"
        "def force(p, Fc, v, u, z):\n    return Fc * v, 0.0\n"
        "MODEL = FrictionModel('stuck', 9, uses=('Fc',), static='Fc', force=force)\n")
    (package / "own_field.py").write_text(
        "from pydantic import Field\n"
        "from fcomp.model.friction._spec import FrictionModel\n"
        "def force(p, Fc, v, u, z):\n    return p.friction_alpha * v, 0.0\n"
        "MODEL = FrictionModel('own', 9, uses=(), static=None, force=force,\n"
        "                      fields={'alpha': Field(1.0)})\n")
    sys.path.insert(0, str(root))
    yield root
    sys.path.remove(str(root))


@pytest.fixture(scope="module")
def compiled(folder):
    """The kernels for models from outside, rk4's and rk4_events', compiled in two processes
    at once (as make's install step compiles the built-in ones) into numba's cache, from
    which this process then loads them: about half a minute less than compiling them here
    one after the other. A kernel already in the cache makes its process short."""
    code = ("import sys\nfrom fcomp import simulate\n"
            f"r = simulate({{**{BASE!r}, 'friction.model': {DAHL!r}, "
            "'solver.method': sys.argv[1], 'solver.horizon': 0.01, 'solver.step': 1e-4})\n"
            "assert r.status == 'ok', r.status\n")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(folder), str(ROOT)])}
    procs = [subprocess.Popen([sys.executable, "-c", code, method], env=env, cwd=folder,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for method in ("rk4_events", "rk4")]
    try:
        for proc in procs:
            _, err = proc.communicate(timeout=900)
            assert proc.returncode == 0, err
    finally:  # a timeout or a failed run leaves no compiling child behind
        for proc in procs:
            if proc.poll() is None:
                proc.kill()
                proc.wait()


@pytest.mark.parametrize("method, step", [("rk4", 1e-5), ("rk4_lugre_exp", 1e-4),
                                          ("rk4_events", 1e-4)])
def test_the_same_file_outside_runs_as_the_built_in_bit_for_bit(folder, compiled, method,
                                                                step):
    over = {**BASE, "solver.method": method, "solver.step": step}
    built_in = simulate({**over, "friction.model": "dahl"})
    outside = simulate({**over, "friction.model": DAHL})
    assert built_in.status == outside.status == "ok"
    for name in built_in.data:
        assert np.array_equal(built_in.data[name], outside.data[name]), name


def test_it_is_validated_and_its_parameters_act_as_a_built_in_s(folder):
    with pytest.raises(ParameterError, match=rf"friction.Fc: must be > 0 under friction.model "
                                             rf"= '{DAHL}'") as err:
        make_params({"friction.model": DAHL, "friction.Fc": 0.0})
    assert "\n" not in str(err.value)
    with pytest.raises(ParameterError, match=r"unknown key 'sigma9'"):
        make_params({"friction.model": DAHL, "friction.sigma9": 1.0})
    for method in ("rk4", "rk4_events"):
        over = {"solver.method": method}
        assert unused(make_params({**over, "friction.model": DAHL})) == unused(
            make_params({**over, "friction.model": "dahl"}))


@pytest.mark.parametrize("module, says", [
    ("fcomp_test_outside.nosuch", "cannot import the module 'fcomp_test_outside.nosuch' "
                                  "(ModuleNotFoundError"),
    ("fcomp_test_outside.broken", "(RuntimeError: broken on import)"),
    ("fcomp_test_outside.no_model", "defines no MODEL = FrictionModel(...)"),
    ("fcomp_test_outside.own_field", "declares parameters of its own (alpha)"),
    ("fcomp_test_outside.no_slide", "can stick (static) without its slide law"),
])
def test_a_module_that_cannot_serve_is_one_line_exit_2_and_nothing_written(
        folder, tmp_path, module, says):
    cfg = tmp_path / "cfg.toml"
    cfg.write_text(f'name = "own"\n[base]\n"friction.model" = "{module}"\n'
                   '"solver.horizon" = 0.1\n[sweep]\n"observer.k" = [1.0, 2.0]\n')
    res = CliRunner().invoke(app, ["sweep", str(cfg), "--out", str(tmp_path / "out")])
    assert res.exit_code == 2
    line = one_line(res.stderr)
    assert "cfg.toml" in line and "friction.model" in line and says in line, line
    assert not (tmp_path / "out").exists()


CHILD = r"""
import json, sys
from fcomp import simulate
from fcomp.sim import events, packing
r = simulate({"friction.model": sys.argv[1], "solver.method": "rk4_events",
              "solver.step": 1e-4, "solver.horizon": 0.5})
law = packing.outside_law(sys.argv[1])
print(json.dumps({"status": r.status, "F": float(r.data["F"][-1]),
                  "kernel_misses": sum(events.simulate_events_kernel.stats.cache_misses.values()),
                  "law_hits": law._cache_hits}))
"""


def _fresh_process(folder: Path, module: str) -> dict:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(folder), str(ROOT)])}
    res = subprocess.run([sys.executable, "-c", CHILD, module], env=env, cwd=folder,
                         capture_output=True, text=True, timeout=600, check=True)
    return json.loads(res.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_compiled_once_cached_and_compiled_again_when_the_module_changes(tmp_path):
    """Fresh processes, as commands and workers are: the kernels, compiled once for models
    from outside (by the first process, or by the tests above), come from numba's cache
    for a model they were never compiled with, and the callback too from the second
    process on; an edit of the module compiles the callback again, not the kernels (no
    stale law), and changes the run's identity."""
    package = tmp_path / "fcomp_test_outside_edit"
    package.mkdir()
    (package / "__init__.py").write_text("")
    # a comment of its own makes a text that no earlier test session has compiled: the
    # callback's cache outlives the session, keyed by the text
    text = ((ROOT / "fcomp" / "model" / "friction" / "dahl.py").read_text()
            + f"# {uuid.uuid4().hex}\n")
    (package / "dahl.py").write_text(text)
    module = "fcomp_test_outside_edit.dahl"
    first, second = _fresh_process(tmp_path, module), _fresh_process(tmp_path, module)
    assert first["status"] == second["status"] == "ok"
    assert first["law_hits"] == 0 and second["kernel_misses"] == 0
    assert second["law_hits"] == 1 and second["F"] == first["F"] == pytest.approx(4.0)
    sys.path.insert(0, str(tmp_path))
    try:
        before = run_hash(make_params({"friction.model": module}))
        doubled = text.replace("return p.friction_sigma0 * z, v",
                               "return 2 * p.friction_sigma0 * z, v")
        assert doubled != text
        (package / "dahl.py").write_text(doubled)
        from fcomp.model import friction
        friction.outside.cache_clear()
        sys.modules.pop(module)
        assert run_hash(make_params({"friction.model": module})) != before
    finally:
        sys.path.remove(str(tmp_path))
        sys.modules.pop(module, None)
    edited = _fresh_process(tmp_path, module)
    assert edited["law_hits"] == 0 and edited["kernel_misses"] == 0
    assert edited["F"] == pytest.approx(2 * first["F"])
