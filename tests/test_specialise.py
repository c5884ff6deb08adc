"""The kernel compiled for one combination of model choices (fcomp.sim.specialise).

Its claim is that it computes what the generic kernel computes, bit for bit: the literal
types only let LLVM fold the branches on the choices, and no arithmetic changes. The
generic kernel is the reference here (it is checked against the golden logs and the
oracles elsewhere). One combination is compiled (some 20 s cold), chosen so that most
branches take a value other than their default.
"""

from __future__ import annotations

import json
import warnings

import pytest
from numba import typeof, types
from typer.testing import CliRunner

import fcomp.sim.jit
from fcomp import make_params, simulate
from fcomp.cli import app
from fcomp.sim import kernel, specialise
from fcomp.sim import simulate as sim
from fcomp.sim.packing import FIELDS

#: Away from the defaults: LuGre under the exponential bristle step, Pade-2, Hermite
#: delays, the reference filter and the projection (observer.a_max) on.
CASE = {"friction.model": "lugre", "solver.method": "rk4_lugre_exp", "solver.step": 1e-4,
        "predictor.name": "pade2", "measurement.interp": "hermite", "reference.filter": True,
        "observer.a_max": 0.94, "solver.horizon": 3.0}


def _literal_signatures() -> set:
    """The signatures of the RK4 kernel in this process with literal-typed choices."""
    return {sig for sig in kernel.simulate_kernel.overloads
            if any(isinstance(t, types.Literal) for t in sig[0].types)}


@pytest.mark.filterwarnings("error::RuntimeWarning")  # no fallback to the generic kernel
def test_the_specialised_kernel_logs_the_generic_kernels_bits():
    generic = simulate(CASE, specialise=False)
    special = simulate(CASE, specialise=True)
    assert generic.status == special.status == "ok"
    for name, column in generic.data.items():
        assert column.tobytes() == special.data[name].tobytes(), name
    args = sim.probe_args(make_params(CASE))
    sig = specialise.signature(args)
    assert sig in _literal_signatures()
    run, _ = sim.kernel_call(make_params(CASE), specialised=True)  # what simulate() calls
    assert run is kernel.simulate_kernel.overloads[sig].entry_point
    # the key a later process looks its cache up by is the one this one compiled for
    assert fcomp.sim.jit.in_cache(kernel.simulate_kernel, args, sig)


def _spy(monkeypatch) -> list:
    """The signatures fcomp.sim.specialise.entry is asked for from now on."""
    asked, real = [], specialise.entry

    def entry(dispatcher, args):
        asked.append(specialise.signature(args))
        return real(dispatcher, args)

    monkeypatch.setattr(specialise, "entry", entry)
    return asked


def _sets(case: dict) -> list[str]:
    return [a for k, v in case.items() for a in ("--set", f"{k}={str(v).lower()}")]


@pytest.mark.parametrize("how", ["option", "environment"])
def test_fcomp_run_specialises_with_the_same_numbers(monkeypatch, how):
    outs = [CliRunner().invoke(app, ["run", *_sets(CASE), "--json"])]
    asked = _spy(monkeypatch)
    if how == "environment":
        monkeypatch.setenv(specialise.ENV, "1")
    outs.append(CliRunner().invoke(app, ["run", *_sets(CASE), "--json",
                                         *(["--specialise"] if how == "option" else [])]))
    assert [o.exit_code for o in outs] == [0, 0], [o.output for o in outs]
    plain, special = (json.loads(o.stdout) for o in outs)
    plain.pop("wall_time"), special.pop("wall_time")
    assert plain == special
    assert len(asked) == 1


def test_a_sweep_specialises_its_runs_with_the_same_numbers(tmp_path, monkeypatch):
    """In one process (backend sequential), so that the spy sees every run: the model
    choices of CASE, so that the kernel compiled above serves."""
    base = ["sweep", "table2", "--only", "case=pade2", "--only", "observer.k=5",
            "--backend", "sequential", "-q",
            *_sets({k: v for k, v in CASE.items() if k != "predictor.name"})]
    outs = [CliRunner().invoke(app, [*base, "--out", str(tmp_path / "plain")])]
    asked = _spy(monkeypatch)
    outs.append(CliRunner().invoke(app, [*base, "--out", str(tmp_path / "special"),
                                         "--specialise"]))
    assert [o.exit_code for o in outs] == [0, 0], [o.output for o in outs]
    from fcomp.sweep.store import read_table

    tables = [read_table(tmp_path / side / "table2" / "metrics.parquet")[0]
              for side in ("plain", "special")]
    names = ["run_hash", "rise_time", "settling_time", "steady_state", "iae"]
    plain, special = (t.sort_values("run_hash")[names].reset_index(drop=True) for t in tables)
    assert len(plain) == 3 and plain.equals(special)
    assert len(asked) == 3 and len(set(asked)) == 1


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
    monkeypatch.setattr(fcomp.sim.jit, "in_cache", lambda dispatcher, args, sig=None: False)
    monkeypatch.setattr(sim, "compile_notice", sim._print_notice)
    monkeypatch.setattr(specialise, "entry", lambda dispatcher, args: dispatcher)
    quick = {"solver.horizon": 0.05, "solver.step": 1e-3, "measurement.delay": 0.0}
    for p in (quick, quick, {**quick, "predictor.name": "euler"}):
        simulate(p, specialise=True)
    lines = capsys.readouterr().err.splitlines()
    assert lines == [sim.compile_message("rk4", specialised=True)] * 2
    assert "for this run's model choices" in lines[0]


def test_a_sweep_without_a_plain_rk4_run_says_the_option_changes_nothing(tmp_path):
    out = CliRunner().invoke(app, ["sweep", "table2", "--out", str(tmp_path), "--specialise",
                                   "--only", "case=pade1", "--only", "observer.k=5",
                                   "--only", "measurement.delay=0.1", "-q",
                                   "--set", "solver.horizon=0.5"])
    assert out.exit_code == 0, out.output
    assert "--specialise changes nothing here: no run uses rk4" in out.stderr


def test_the_sweep_driver_compiles_each_combination_once(monkeypatch):
    """Before workers start (fcomp.sim.warm.warm_specialised): one compile per combination
    the cache lacks, none for rk4_events, announced once with their number."""
    from fcomp.sim import warm

    asked, told = [], []
    monkeypatch.setattr(specialise, "entry",
                        lambda dispatcher, args: asked.append(specialise.signature(args)))
    params = [make_params({**CASE, "observer.k": k}) for k in (1.0, 3.0)]
    params += [make_params({**CASE, "predictor.name": "euler"}),
               make_params({"solver.method": "rk4_events"})]
    monkeypatch.setattr(fcomp.sim.jit, "in_cache", lambda dispatcher, args, sig=None: False)
    assert warm.warm_specialised(params, told.append) == 2
    assert len(asked) == 2 and len(set(asked)) == 2
    assert len(told) == 1 and told[0].startswith("compiling the rk4 kernel for 2 combinations")
    cached = specialise.signature(sim.probe_args(params[0]))  # as if the cache held CASE's
    monkeypatch.setattr(fcomp.sim.jit, "in_cache", lambda dispatcher, args, sig=None:
                        sig == cached)
    asked.clear()
    assert warm.warm_specialised(params) == 1 and len(asked) == 1 and asked[0] != cached


def test_a_cache_that_gives_another_signature_is_not_used(monkeypatch):
    """numba issue 4807: an index naming another signature's file. The overload numba
    then registers is not the one asked for, and the generic kernel runs instead."""
    class Fake:
        overloads: dict = {}

        def compile(self, sig):
            return "another combination's kernel"

    fake = Fake()
    with pytest.warns(RuntimeWarning, match="other model choices"):
        assert specialise.entry(fake, sim.probe_args(make_params(CASE))) is fake


def test_cache_entries_racing_to_be_saved_keep_their_own_code(tmp_path, monkeypatch):
    """Two processes that both read the index before either saved (numba issue 4807): with
    numba's numbering both take the first free name and one key can end up naming the
    other's code; fcomp's data files are named by their keys (fcomp.sim.jit.KeyedDataFile),
    so a lost race loses an index entry at worst, and every key names its own code."""
    from numba.core.caching import IndexDataCacheFile

    def race(cls):
        f = cls(str(tmp_path / cls.__name__), "kernel-1.py311", "stamp")
        (tmp_path / cls.__name__).mkdir()
        monkeypatch.setattr(f, "_load_index", lambda: {})  # both read it empty
        for key in ("generic", "specialised"):
            f.save(key, f"code of {key}")
        monkeypatch.undo()
        names = set(f._load_index().values())
        return f, names

    numbered, names = race(IndexDataCacheFile)
    # one file for both keys, holding the last writer's code: an index that names the
    # generic key there (the other order of the index writes) loads the specialised code
    assert len(list((tmp_path / "IndexDataCacheFile").glob("*.nbc"))) == 1
    assert numbered._load_data(names.pop()) == "code of specialised"
    keyed, names = race(fcomp.sim.jit.KeyedDataFile)
    assert keyed.load("specialised") == "code of specialised" and keyed.load("generic") is None
    files = sorted((tmp_path / "KeyedDataFile").glob("*.nbc"))
    assert sorted(keyed._load_data(f.name) for f in files) == ["code of generic",
                                                              "code of specialised"]


def test_a_tuning_specialises_its_evaluations(tmp_path, monkeypatch):
    """fcomp tune --specialise (here the library call, in one process): every evaluation
    runs on the kernel of CASE's model choices."""
    from fcomp.experiment import config as cfg
    from fcomp.experiment.selection import select
    from fcomp.studies import tune

    base = {k: v for k, v in CASE.items() if k != "predictor.name"}
    exp = select(cfg.load("table2", base=base), {"case": ["pade2"],
                                                  "measurement.delay": [0.1]})
    asked = _spy(monkeypatch)
    spec = tune.TuneSpec("observer.k", 1.0, 5.0, grid=3, maxiter=2, xtol=0.5)
    summary = tune.tune(exp, spec, tmp_path, backend="sequential", specialise=True)
    assert summary.ran > 0 and len(asked) == summary.ran and len(set(asked)) == 1


def test_a_combination_numba_cannot_compile_runs_on_the_generic_kernel(monkeypatch):
    """One warning line naming numba's error, and the generic kernel's result."""
    from numba.core.errors import TypingError

    monkeypatch.setattr(specialise, "_UNCOMPILABLE", set())

    class Failing:
        overloads: dict = {}

        tried = 0

        def compile(self, sig):
            Failing.tried += 1
            raise TypingError("Failed in nopython mode pipeline\nmore lines")

    failing = Failing()
    args = sim.probe_args(make_params(CASE))
    with pytest.warns(RuntimeWarning, match="does not compile for this run's model choices "
                                            r"\(TypingError: Failed in nopython mode"):
        assert specialise.entry(failing, args) is failing
    # its next runs take the generic kernel without compiling or warning again
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert specialise.entry(failing, args) is failing
    assert Failing.tried == 1


def test_a_notice_hook_of_three_arguments_is_told_a_specialised_compile(monkeypatch):
    """A compile_notice written for (event, method, seconds) alone, as before specialised
    kernels, hears of one without the keyword it does not take; one that takes the keyword
    gets it."""
    monkeypatch.setattr(sim, "_checked", set())
    monkeypatch.setattr(fcomp.sim.jit, "in_cache", lambda dispatcher, args, sig=None: False)
    monkeypatch.setattr(specialise, "entry", lambda dispatcher, args: dispatcher)
    quick = {"solver.horizon": 0.05, "solver.step": 1e-3, "measurement.delay": 0.0}
    plain, keyed = [], []
    monkeypatch.setattr(sim, "compile_notice", lambda event, method, s: plain.append(event))
    simulate(quick, specialise=True)
    monkeypatch.setattr(sim, "compile_notice",
                        lambda event, method, s, **kw: keyed.append((event, kw)))
    simulate({**quick, "predictor.name": "euler"}, specialise=True)
    assert plain == ["start", "end"]
    assert keyed == [("start", {"specialised": True}), ("end", {"specialised": True})]
