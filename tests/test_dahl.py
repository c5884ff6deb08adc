"""Dahl's friction model (fcomp.sim.blocks.friction, declared in fcomp.model.friction):
dz/dt = v - sigma0 |v| z / Fc, F = sigma0 z (Dahl 1968; Canudas de Wit et al. 1995, sec. II).

Oracles: the law written again from that equation; the closed form of z in the distance
slid, z(x) = Fc/sigma0 (1 - exp(-sigma0 (x - x0)/Fc)) while v > 0 (dz/dx = 1 - sigma0 z/Fc);
and LuGre, which is Dahl's model when Fs = Fc (h(v) = Fc) and sigma1 = Fv = 0. Every
method besides runs it in tests/test_models.py against a fine RK4 solution.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fcomp import ParameterError, make_params, simulate
from fcomp.model.registry import METHOD
from fcomp.model.relevance import unused
from fcomp.sim.blocks import friction
from fcomp.sim.packing import pack

FC, SIGMA0 = 4.0, 1e5
DAHL = {"friction.model": "dahl", "friction.Fc": FC, "friction.sigma0": SIGMA0}


@pytest.mark.parametrize("v, z", [(0.3, 0.0), (0.3, 2e-5), (-0.2, 1e-5), (0.0, 3e-5),
                                  (1e-3, -4e-5)])
def test_the_law_is_dahls_equation(v, z):
    kp = pack(make_params(DAHL))
    F, dz = friction.friction_force(kp, 0.0, v, 7.0, z)
    assert F == pytest.approx(SIGMA0 * z, rel=1e-15, abs=0)
    assert dz == pytest.approx(v - SIGMA0 * abs(v) * z / FC, rel=1e-13, abs=1e-18)
    # the event method's law does not depend on the direction mode, and is the same
    for d in (-1.0, 0.0, 1.0):
        assert friction.mode_friction(kp, FC, d, v, 7.0, z) == (F, dz)


def test_the_exact_bristle_step_solves_dahls_equation_at_a_held_velocity():
    """At a held v the bristle equation is linear: z(tau) = z_ss + (z0 - z_ss) e^(-a tau)
    with a = sigma0 |v| / Fc and z_ss = Fc sgn(v) / sigma0 (no Stribeck level)."""
    kp = pack(make_params(DAHL))
    for v, z0, tau in ((0.01, 0.0, 1e-4), (-0.02, 3e-5, 2e-5), (1e-6, -1e-5, 1e-3)):
        a = SIGMA0 * abs(v) / FC
        z_ss = math.copysign(FC / SIGMA0, v)
        want = z_ss + (z0 - z_ss) * math.exp(-a * tau)
        assert friction.bristle_exact(kp, z0, v, tau, FC) == pytest.approx(want, rel=1e-13)


OPEN = {**DAHL, "controller.form": "open_loop", "observer.compensation": False,
        "reference.filter": False, "reference.amplitude": 10.0, "plant.v0": 0.5,
        "solver.horizon": 0.5, "solver.log_interval": 1e-3}


@pytest.mark.parametrize("method", sorted(METHOD))
def test_the_force_follows_the_closed_form_in_the_distance_slid(method):
    """A mass pushed by 10 N (more than Fc) from v0 = 0.5 m/s never stops, so F(t) =
    Fc (1 - exp(-sigma0 (x(t) - x0)/Fc)) at every logged instant, whatever the time
    integration; the bristles saturate within sigma0 x / Fc ~ 5, i.e. 0.2 mm."""
    step = {"rk4": 1e-6, "rk4_lugre_exp": 1e-5, "rk4_events": 1e-5}[method]
    r = simulate({**OPEN, "solver.method": method, "solver.step": step})
    assert r.status == "ok" and np.all(r.data["v"] > 0)
    want = FC * (1.0 - np.exp(-SIGMA0 * (r.data["x"] - r.data["x"][0]) / FC))
    assert np.max(np.abs(r.data["F"] - want)) < 1e-6 * FC
    assert r.data["F"][-1] == pytest.approx(FC, rel=1e-12)  # saturated: F = Fc


@pytest.mark.parametrize("method", sorted(METHOD))
def test_dahl_is_lugre_without_stribeck_damping_or_viscosity(method):
    """In closed loop, observer and predictor on (Table 3's setting at k = 1, T_d = 0.1):
    Dahl's runs equal LuGre's with Fs = Fc, sigma1 = 0 and Fv = 0, bit for bit: LuGre's
    level Fc + (Fs - Fc) e is then Fc exactly and its extra terms are exact zeros."""
    step = 1e-5 if method == "rk4" else 1e-4  # plain RK4 resolves the bristles' fast decay
    base = {"observer.k": 1.0, "measurement.delay": 0.1, "predictor.name": "pade1",
            "solver.method": method, "solver.step": step, "solver.horizon": 4.0}
    dahl = simulate({**base, **DAHL})
    lugre = simulate({**base, "friction.model": "lugre", "friction.Fc": FC,
                      "friction.Fs": FC, "friction.sigma0": SIGMA0, "friction.sigma1": 0.0,
                      "friction.Fv": 0.0})
    assert dahl.status == lugre.status == "ok"
    for name in dahl.data:
        assert np.array_equal(dahl.data[name], lugre.data[name]), name


def test_a_zero_coulomb_level_is_refused_in_one_line():
    with pytest.raises(ParameterError, match=r"friction.Fc: must be > 0 under friction.model "
                                             r"= 'dahl'") as err:
        make_params({**DAHL, "friction.Fc": 0.0})
    assert "\n" not in str(err.value)


def test_only_fc_sigma0_and_the_drift_act():
    acting = {f"friction.{n}" for n, _ in make_params(DAHL).friction} - unused(make_params(DAHL))
    assert acting == {"friction.model", "friction.Fc", "friction.sigma0", "friction.fc_ramp",
                      "friction.fc_step"}
