"""The kernel compiled for one combination of model choices (fcomp.sim.specialise).

Its claim is that it computes what the generic kernel computes, bit for bit: the literal
types only let LLVM fold the branches on the choices, and no arithmetic changes. The
generic kernel is the reference here (it is checked against the golden logs and the
oracles elsewhere). One combination is compiled (some 20 s cold), chosen so that most
branches take a value other than their default.
"""

from __future__ import annotations

import json
import os

import pytest
from numba import typeof, types
from typer.testing import CliRunner

from fcomp import make_params, simulate
from fcomp.cli import app
from fcomp.sim import simulate as sim
from fcomp.sim import specialise
from fcomp.sim.packing import FIELDS

#: Away from the defaults: LuGre under the exponential bristle step, Pade-2, Hermite
#: delays, the reference filter and the projection (observer.a_max) on.
CASE = {"friction.model": "lugre", "solver.method": "rk4_lugre_exp", "solver.step": 1e-4,
        "predictor.name": "pade2", "measurement.interp": "hermite", "reference.filter": True,
        "observer.a_max": 0.94, "solver.horizon": 3.0}


def test_the_specialised_kernel_logs_the_generic_kernels_bits():
    generic = simulate(CASE, specialise=False)
    special = simulate(CASE, specialise=True)
    assert generic.status == special.status == "ok"
    for name, column in generic.data.items():
        assert column.tobytes() == special.data[name].tobytes(), name


def test_the_cli_options_give_the_same_numbers():
    sets = [a for k, v in CASE.items() for a in ("--set", f"{k}={str(v).lower()}")]
    outs = [CliRunner().invoke(app, ["run", *sets, "--json", *extra])
            for extra in ([], ["--specialise"])]
    assert [o.exit_code for o in outs] == [0, 0], [o.output for o in outs]
    plain, special = (json.loads(o.stdout) for o in outs)
    plain.pop("wall_time"), special.pop("wall_time")
    assert plain == special


def test_its_signature_fixes_the_model_choices_and_nothing_else():
    p = make_params(CASE)
    args = sim.probe_args(p)
    sig = specialise.signature(args)
    kp = args[0]
    generic = typeof(kp)
    for name, fixed, plain in zip(type(kp)._fields, sig[0].types, generic.types):
        if name in specialise.MODEL_CHOICES:
            assert isinstance(fixed, types.Literal) and fixed.literal_value == getattr(kp, name)
        else:
            assert fixed == plain, name
    assert sig[1:] == tuple(typeof(a) for a in args[1:])


def test_every_integer_field_is_a_choice_or_a_number_of_the_run():
    """A new integer or switch in the kernel's tuple must be sorted into one or the other:
    a model choice left out is not specialised, a number of the run put in compiles a
    kernel for each of its values."""
    numbers = {"n_steps", "log_every", "ring_size", "measurement_seed"}
    ints = {f.name for f in FIELDS if f.kind in (int, bool)}
    assert set(specialise.MODEL_CHOICES) | numbers == ints
    assert not set(specialise.MODEL_CHOICES) & numbers


@pytest.mark.parametrize("env, expected", [(None, False), ("1", True), ("0", False)])
def test_the_default_comes_from_the_environment(monkeypatch, env, expected):
    if env is None:
        monkeypatch.delenv(specialise.ENV, raising=False)
    else:
        monkeypatch.setenv(specialise.ENV, env)
    assert specialise.wanted(None) is expected
    assert specialise.wanted(False) is False and specialise.wanted(True) is True


def test_the_event_method_runs_its_one_kernel(monkeypatch):
    """rk4_events is not specialised: the option changes nothing there."""
    calls = []
    monkeypatch.setattr(specialise, "entry", lambda *a: calls.append(a))
    p = {"solver.method": "rk4_events", "solver.horizon": 0.5, "solver.step": 1e-3}
    assert simulate(p, specialise=True).status == "ok"
    assert calls == []


def test_a_specialised_compile_is_announced_once_per_combination(monkeypatch, capsys):
    """As if numba's cache held no kernel: the notice names what compiles, once for each
    combination of choices (the generic kernel runs in its place: nothing compiles)."""
    import fcomp.sim.jit

    monkeypatch.setattr(sim, "_checked", set())
    monkeypatch.setattr(fcomp.sim.jit, "in_cache", lambda dispatcher, args, types=None: False)
    monkeypatch.setattr(sim, "compile_notice", sim._print_notice)
    monkeypatch.setattr(specialise, "entry", lambda dispatcher, args: dispatcher)
    quick = {"solver.horizon": 0.05, "solver.step": 1e-3, "measurement.delay": 0.0}
    for p in (quick, quick, {**quick, "predictor.name": "euler"}):
        simulate(p, specialise=True)
    lines = capsys.readouterr().err.splitlines()
    assert lines == [sim.compile_message("rk4", specialised=True)] * 2
    assert "for this run's model choices" in lines[0]


def test_the_sweep_option_leaves_the_environment_as_it_was(tmp_path, monkeypatch):
    monkeypatch.delenv(specialise.ENV, raising=False)
    out = CliRunner().invoke(app, ["sweep", "table2", "--out", str(tmp_path), "--dry-run",
                                   "--specialise"])
    assert out.exit_code == 0, out.output
    assert specialise.ENV not in os.environ
