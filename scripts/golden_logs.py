"""Write tests/golden/kernel_logs.npz: the kernel's logs for a few short runs that together
use every registered model choice (friction model, observer function, predictor, reference,
controller form, step method, delay interpolation) and every option of the loop.

Golden files catch change; they prove nothing about correctness (the tests with outside
oracles do that). tests/test_golden.py reruns each configuration stored in the file and
asserts the log is equal bit for bit. Regenerate only for a deliberate change of numbers:

    python scripts/golden_logs.py
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from fcomp import make_params, simulate
from fcomp.model.friction import MODELS
from fcomp.model.predictor import PREDICTORS

OUT = Path(__file__).resolve().parents[1] / "tests" / "golden" / "kernel_logs.npz"
TABLE2 = {"controller.Kp": 4.0, "controller.Kv": 20.0, "reference.filter": False,
          "observer.a_max": 0.94, "solver.log_interval": 0.005}

#: name -> parameter overrides; between them every registry key appears at least once.
CONFIGS = {
    "coulomb_pade1": {**TABLE2, "friction.model": "coulomb", "predictor.name": "pade1",
                      "observer.k": 5.0, "solver.horizon": 2.0},
    "lugre_heun": {**TABLE2, "friction.model": "lugre", "predictor.name": "heun",
                   "observer.k": 3.0, "measurement.delay": 0.2, "solver.step": 2.5e-5,
                   "solver.horizon": 1.0},
    "lugre_exp_euler": {**TABLE2, "friction.model": "lugre", "predictor.name": "euler",
                        "solver.method": "rk4_lugre_exp", "solver.step": 5e-4,
                        "solver.horizon": 3.0},
    "stick_slip_general": {"friction.model": "stick_slip", "predictor.name": "general",
                           "predictor.coeffs": [0.1, 0.005, 1.6e-4], "predictor.N": 30.0,
                           "observer.g": "power", "observer.mu": 1.5,
                           "controller.form": "ramp", "reference.kind": "ramp",
                           "reference.amplitude": 0.3, "reference.start": 0.2,
                           "measurement.interp": "hermite", "measurement.noise_x": 1e-4,
                           "measurement.noise_v": 1e-3, "measurement.quant_x": 1e-5,
                           "measurement.seed": 7, "controller.assumed_delay": 0.12,
                           "friction.fc_ramp": 0.2, "friction.fc_step": 1.0,
                           "friction.fc_step_time": 1.0, "solver.horizon": 2.0,
                           "solver.log_interval": 0.005},
    "viscous_square_none": {"friction.model": "coulomb_viscous", "predictor.name": "none",
                            "observer.g": "quadratic", "reference.kind": "square",
                            "reference.period": 1.0, "solver.horizon": 2.0,
                            "solver.log_interval": 0.005},
    "none_triangle_pade2": {"friction.model": "none", "predictor.name": "pade2",
                            "observer.g": "abs", "reference.kind": "triangle",
                            "reference.period": 2.0, "controller.form": "ramp",
                            "solver.horizon": 2.0, "solver.log_interval": 0.005},
    "coulomb_sine_eq28": {"friction.model": "coulomb", "predictor.name": "pade2_eq28",
                          "reference.kind": "sine", "reference.frequency": 1.0,
                          "measurement.quant_v": 1e-3, "observer.a_hat0": 0.3,
                          "plant.v0": 0.1, "plant.x0": 0.05, "solver.horizon": 2.0,
                          "solver.log_interval": 0.005},
    "coulomb_exact_nocomp": {**TABLE2, "friction.model": "coulomb", "predictor.name": "exact",
                             "observer.compensation": False, "measurement.delay": 0.3,
                             "solver.horizon": 2.0},
    # the event-located method that both paper tables use, and its options
    "events_table2_pade1": {**TABLE2, "friction.model": "coulomb", "predictor.name": "pade1",
                            "observer.k": 5.0, "solver.method": "rk4_events",
                            "solver.step": 1e-3, "solver.horizon": 3.0},
    "events_lugre_none": {**TABLE2, "friction.model": "lugre", "predictor.name": "none",
                          "observer.k": 3.0, "measurement.delay": 0.2,
                          "solver.method": "rk4_events", "solver.step": 2.5e-4,
                          "solver.horizon": 2.0},
    "events_stick_slip_deadband": {"friction.model": "stick_slip", "predictor.name": "euler",
                                   "observer.sign": "deadband", "observer.sign_eps": 1e-4,
                                   "friction.rest_velocity": 1e-9, "measurement.bias_v": 1e-9,
                                   "reference.kind": "square", "reference.period": 1.0,
                                   "friction.fc_step": 0.5, "friction.fc_step_time": 0.7,
                                   "solver.method": "rk4_events", "solver.step": 1e-3,
                                   "solver.horizon": 2.0, "solver.log_interval": 0.005},
    "events_viscous_tanh": {**TABLE2, "friction.model": "coulomb_viscous",
                            "predictor.name": "heun", "observer.sign": "tanh",
                            "observer.sign_eps": 1e-2, "solver.method": "rk4_events",
                            "solver.step": 1e-3, "solver.horizon": 2.0},
    # no feedback: the reference is the applied force (5 N > Fc, the mass breaks away)
    "open_loop_coulomb": {"friction.model": "coulomb", "controller.form": "open_loop",
                          "reference.amplitude": 5.0, "solver.horizon": 1.0,
                          "solver.log_interval": 0.005},
    "open_loop_events": {"friction.model": "coulomb", "controller.form": "open_loop",
                         "reference.kind": "sine", "reference.amplitude": 5.0,
                         "solver.method": "rk4_events", "solver.step": 1e-3,
                         "solver.horizon": 2.0, "solver.log_interval": 0.005},
}

#: Every friction model that no case above names runs in two more: the fixed-step method
#: (with the exact bristle step if it has a bristle state) and the event method, so that a
#: model added in its own module (fcomp.model.friction) gets golden logs by regenerating.
for _m in MODELS:
    if not any(over.get("friction.model", "coulomb") == _m.name for over in CONFIGS.values()):
        CONFIGS[f"{_m.name}_{'exp' if _m.bristle else 'rk4'}_pade1"] = {
            **TABLE2, "friction.model": _m.name, "predictor.name": "pade1",
            "solver.method": "rk4_lugre_exp" if _m.bristle else "rk4", "solver.step": 5e-4,
            "solver.horizon": 2.0}
        CONFIGS[f"events_{_m.name}_euler"] = {
            **TABLE2, "friction.model": _m.name, "predictor.name": "euler",
            "measurement.delay": 0.2, "solver.method": "rk4_events", "solver.step": 2.5e-4,
            "solver.horizon": 2.0}

#: Likewise every predictor that no case above names (fcomp.model.predictor): one
#: run under the fixed-step and one under the event method, each at Table 2's settings
#: (with two coefficients of the pade2 kind at T_d = 0.1 for one that reads
#: predictor.coeffs).
_DEFAULT_PREDICTOR = make_params({}).predictor.name
for _v in PREDICTORS:
    if not any(over.get("predictor.name", _DEFAULT_PREDICTOR) == _v.name
               for over in CONFIGS.values()):
        _own = {"predictor.name": _v.name}
        if "coeffs" in _v.uses:
            _own["predictor.coeffs"] = [0.1, 0.005]
        CONFIGS[f"coulomb_rk4_{_v.name}"] = {
            **TABLE2, "friction.model": "coulomb", **_own, "solver.step": 5e-4,
            "solver.horizon": 2.0}
        CONFIGS[f"events_coulomb_{_v.name}"] = {
            **TABLE2, "friction.model": "coulomb", **_own, "solver.method": "rk4_events",
            "solver.step": 1e-3, "solver.horizon": 2.0}


def main() -> None:
    arrays = {}
    for name, over in CONFIGS.items():
        r = simulate(over)
        arrays[name] = np.column_stack([r.data[c] for c in r.data])
        arrays[f"{name}.status"] = np.array(r.status)
        print(f"{name}: {r.status}, {len(r.t)} rows")
    arrays["configs"] = np.array(json.dumps(CONFIGS))
    arrays["columns"] = np.array(json.dumps(list(r.data)))
    OUT.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(OUT, **arrays)
    print(f"wrote {OUT} ({OUT.stat().st_size / 1024:.0f} KiB)")


if __name__ == "__main__":
    main()
