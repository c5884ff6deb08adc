"""Parameters of one simulation: validated, frozen, with the paper's Table 1 as defaults.

A :class:`SimParams` is a tree of small frozen pydantic models, one per block of Figure 1.
The dotted path of a field (``observer.k``, ``measurement.delay``, ``predictor.name``) is the
name used in TOML configs, sweep axes, Parquet columns and reports alike.

The metric conventions (:class:`Metrics`, the ``metrics.*`` names) are not part of a
simulation: they are how its response is measured afterwards (fcomp.sim.metrics), so they are
validated here but kept apart from SimParams and from the run's identity (:func:`run_hash`).

Invalid input raises :class:`fcomp.errors.ParameterError` with a message that names the
parameter and the allowed values; nothing else escapes :func:`make_params`.
"""

from __future__ import annotations

import hashlib
import json
import math
import typing
from typing import Annotated, Any, Literal, Union

from pydantic import (BaseModel, ConfigDict, Field, StringConstraints, ValidationError,
                      create_model, model_validator)

from fcomp.errors import ParameterError, format_validation_error
from fcomp.model.friction import MODELS as FRICTION_MODELS, source_digest
from fcomp.model.friction import resolve as resolve_friction
from fcomp.model.registry import CHOICES, MAX_PREDICTOR_ORDER


def _names(dotted: str):
    """The Literal type of a model choice: the keys of its registry (fcomp.model.registry)."""
    return Literal[tuple(CHOICES[dotted])]

#: Memory guards: the decimated log and the delay-line buffers are allocated up front.
MAX_LOG_ROWS = 2e7  # 2e7 rows x 13 columns x 8 bytes = 2 GB
MAX_DELAY_STEPS = 1e7
#: Time guard: RK4 steps of one run (horizon / step). At the kernel's 0.2-1 us a step this
#: is 4 to 17 minutes of one core; the paper's runs take 4e5 (Table 2) to 1.6e6 (Table 3).
MAX_STEPS = 1e9
#: Guards of a config and the command line, checked before anything is expanded or run:
#: runs of one config (the cartesian product of every block times its samples): each run
#: holds its validated parameters, about 4 kB, made in 0.2 ms, so that 1e5 runs take 0.4 GB
#: and 20 s to expand; the robustness study has 4,200.
MAX_RUNS = 100_000
#: digits of an integer in a config or a --set value: Python reads at most 4300 digits of
#: an integer (sys.int_info.default_max_str_digits); no parameter needs more than a few.
MAX_INT_DIGITS = 4300
#: nesting of arrays and tables in a config or a value: a config needs 4 (a sweep block, an
#: axis, a distribution, its bounds); parsing a deeper one runs out of Python's stack.
MAX_NESTING = 32
#: bytes of a config's text stored in the metadata of each table (fcomp.sweep.provenance): a
#: larger config is recorded by its size and SHA-256 only.
MAX_CONFIG_TEXT = 256 * 1024

_STRICT = ConfigDict(extra="forbid", frozen=True, strict=True)  # "3" or true is no number


class Plant(BaseModel):
    """The mass of eqs. (1)-(2)."""

    model_config = _STRICT
    M: float = Field(5.0, gt=0, allow_inf_nan=False, description="total mass [kg] (Table 1)")
    x0: float = Field(0.0, allow_inf_nan=False, description="initial position [m]")
    v0: float = Field(0.0, allow_inf_nan=False, description="initial velocity [m/s]")


#: A module path, "package.module": a friction model of one's own (fcomp.model.friction.outside)
_ModulePath = Annotated[str, StringConstraints(pattern=r"^[A-Za-z_]\w*(\.[A-Za-z_]\w*)+$")]


class _FrictionBlock(BaseModel):
    """The friction block's own fields: the model's name and the three levels of the
    classical friction map that most models share (Coulomb, break-away, viscous)."""

    model_config = _STRICT
    model: Union[_names("friction.model"), _ModulePath] = Field(
        "coulomb", description="friction law: eq. (2), LuGre eqs. (68)-(70), a variant, or "
                               "the module path of a model of your own (mymodels.dahl)")
    Fc: float = Field(4.0, ge=0, allow_inf_nan=False, description="Coulomb level [N]")
    Fs: float = Field(4.7, ge=0, allow_inf_nan=False, description="stick (break-away) level [N]")
    Fv: float = Field(0.4, ge=0, allow_inf_nan=False, description="viscous coefficient [Ns/m]")

    @model_validator(mode="after")
    def _positive(self):
        for name in resolve_friction(self.model).positive:
            if getattr(self, name) <= 0:
                raise ValueError(f"friction.{name}: must be > 0 under friction.model = "
                                 f"'{self.model}', whose law divides by it")
        return self


#: The friction block's fields after the models' own: Fc's drift for robustness studies
#: and the stiction reading of rk4_events.
_FRICTION_TAIL = {
    "fc_ramp": Field(0.0, allow_inf_nan=False, description="drift of Fc [N/s]"),
    "fc_step": Field(0.0, allow_inf_nan=False, description="jump of Fc [N]"),
    "fc_step_time": Field(0.0, ge=0, allow_inf_nan=False, description="time of the jump [s]"),
    "rest_velocity": Field(
        0.0, ge=0, allow_inf_nan=False,
        description="stiction reading of rk4_events [m/s]: a sliding mass that slows below "
                    "this speed is at rest (and sticks if the contact holds the applied "
                    "force); 0 = off, a mass rests only where v reaches 0"),
}


def _friction_fields() -> dict[str, tuple[type, Any]]:
    """The fields the friction models bring (fcomp.model.friction, each model's
    ``fields``, by code), then :data:`_FRICTION_TAIL`; a name declared twice is an error
    of the declarations."""
    fields: dict[str, tuple[type, Any]] = {}
    for m in FRICTION_MODELS:
        for name, info in m.fields.items():
            if name in fields or name in _FrictionBlock.model_fields:
                raise TypeError(f"friction.{name} is declared twice (again by {m.name})")
            fields[name] = (float, info)
    return fields | {name: (float, info) for name, info in _FRICTION_TAIL.items()}


Friction = create_model(
    "Friction", __base__=_FrictionBlock, __module__=__name__,
    __doc__="Friction acting on the mass: Coulomb (eq. 2), LuGre (eqs. 68-70) and variants, "
            "with the parameters the models of fcomp.model.friction declare.",
    **_friction_fields())


class Controller(BaseModel):
    """Smith-predictor velocity and position loops, eqs. (55)-(66)."""

    model_config = _STRICT
    form: _names("controller.form") = Field(
        "step", description="step tracking eqs. (55)-(57), ramp tracking (58)-(60), or "
                            "open_loop (no feedback: r(t) is the applied force)")
    Kp: float = Field(5.0, gt=0, allow_inf_nan=False, description="position pole [1/s] (Table 1)")
    Kv: float = Field(15.0, gt=0, allow_inf_nan=False, description="velocity pole [1/s] (Table 1)")
    assumed_delay: float | None = Field(
        None,
        ge=0,
        allow_inf_nan=False,
        description="delay in the Smith models and predictor [s]; unset = measurement.delay",
    )


class Reference(BaseModel):
    """The reference r(t) and the reference filter H_p(s) = 1/(1 + s/w_pc), eq. (67)."""

    model_config = _STRICT
    kind: _names("reference.kind") = Field(
        "step", description="reference signal r(t)")
    amplitude: float = Field(1.0, allow_inf_nan=False,
                             description="step size [m]; ramp: slope [m/s]")
    start: float = Field(0.0, ge=0, allow_inf_nan=False, description="step/ramp start [s]")
    period: float = Field(10.0, gt=0, allow_inf_nan=False, description="square/triangle [s]")
    frequency: float = Field(0.5, gt=0, allow_inf_nan=False, description="sine [Hz]")
    filter: bool = Field(True, description="reference filter H_p(s) on")
    w_pc: float = Field(3.0, gt=0, allow_inf_nan=False, description="cut-off [rad/s] (Table 1)")


class Observer(BaseModel):
    """The friction observer of eqs. (32)-(33) and the compensation u_c + M*a_hat*sgn(v_hat)."""

    model_config = _STRICT
    g: _names("observer.g") = Field(
        "lncosh", description="observer function g(v), eqs. (32)-(33)")
    k: float = Field(1.0, ge=0, allow_inf_nan=False, description="observer gain")
    alpha: float = Field(1.0, gt=0, allow_inf_nan=False, description="lncosh slope [s/m]")
    mu: float = Field(2.0, gt=0, allow_inf_nan=False,
                      description="power exponent (observer.g = power)")
    compensation: bool = Field(True, description="add M*a_hat*sgn(v_hat) to the control")
    a_max: float | None = Field(
        None, gt=0, allow_inf_nan=False,
        description="projection of a_hat onto [0, a_max] with anti-windup [m/s^2]; unset = off",
    )
    bound_on: Literal["estimate", "compensation"] = Field(
        "estimate",
        description="what a_max bounds: the estimate itself (projection with anti-windup) or "
                    "only the estimate used in the compensation (the law runs free)",
    )
    gamma: float = Field(
        1.0, gt=0, allow_inf_nan=False,
        description="gain multiplying the rate of eq. (32); M reads the law as fed with u "
                    "instead of u/M (a candidate reading; Lemma 1 holds for 1 only)",
    )
    a_hat0: float = Field(0.0, allow_inf_nan=False, description="initial estimate [m/s^2]")
    sign: _names("observer.sign") = Field(
        "sgn",
        description="the sign of v_hat in the compensation and eq. (32): sgn (as printed), "
                    "deadband (0 while |v_hat| <= sign_eps) or tanh (tanh(v_hat/sign_eps))",
    )
    sign_eps: float = Field(
        1e-4, gt=0, allow_inf_nan=False,
        description="width of the deadband or tanh sign [m/s]",
    )


class Predictor(BaseModel):
    """The velocity predictor of Figure 3 with derivatives through L(s) = sN/(s+N), eq. (26)."""

    model_config = _STRICT
    name: _names("predictor.name") = Field(
        "pade1", description="velocity predictor of Figure 3 (eqs. 23-31)")
    N: float = Field(100.0, gt=0, allow_inf_nan=False, description="derivative filter [rad/s]")
    coeffs: tuple[float, ...] = Field(
        (), strict=False, description="general: c_1..c_n multiplying L(s)^j (already including T_d^j)"
    )

    @model_validator(mode="after")
    def _coeffs_fit(self) -> "Predictor":
        if self.name == "general" and not 1 <= len(self.coeffs) <= MAX_PREDICTOR_ORDER:
            raise ValueError(
                f"predictor.coeffs: 'general' needs 1 to {MAX_PREDICTOR_ORDER} coefficients"
            )
        if self.name != "general" and self.coeffs:
            raise ValueError("predictor.coeffs: only allowed with predictor.name = 'general'")
        if not all(math.isfinite(c) for c in self.coeffs):
            raise ValueError("predictor.coeffs: must be finite numbers")
        return self


class Measurement(BaseModel):
    """The delayed measurements x_o = x(t - T_d), v_o = v(t - T_d), eq. (18)."""

    model_config = _STRICT
    delay: float = Field(0.1, ge=0, allow_inf_nan=False, description="T_d [s] (Table 1)")
    interp: _names("measurement.interp") = Field(
        "linear", description="delayed value between stored samples")
    noise_x: float = Field(0.0, ge=0, allow_inf_nan=False, description="std of x_o noise [m]")
    noise_v: float = Field(0.0, ge=0, allow_inf_nan=False, description="std of v_o noise [m/s]")
    bias_v: float = Field(0.0, allow_inf_nan=False, description="offset of v_o [m/s]")
    quant_x: float = Field(0.0, ge=0, allow_inf_nan=False, description="encoder step [m]")
    quant_v: float = Field(0.0, ge=0, allow_inf_nan=False, description="velocity step [m/s]")
    seed: int = Field(0, ge=0, description="noise seed")


class Solver(BaseModel):
    """Fixed-step integration (the paper's ode4) and logging."""

    model_config = _STRICT
    method: _names("solver.method") = Field("rk4", description="step method (rk4 = ode4)")
    step: float = Field(1e-4, gt=0, allow_inf_nan=False, description="step h [s]")
    horizon: float = Field(40.0, gt=0, allow_inf_nan=False, description="simulated time [s]")
    log_interval: float = Field(1e-3, gt=0, allow_inf_nan=False,
                                description="interval of the logged time series [s]")
    bound: float = Field(1e6, gt=0, allow_inf_nan=False, description="divergence bound on |state|")


class Metrics(BaseModel):
    """Step-response metric conventions (see fcomp.sim.metrics)."""

    model_config = _STRICT
    signal: Literal["x", "x_o"] = Field(
        "x", description="the response measured: position x or measured x_o")
    rise_low: float = Field(0.1, ge=0, lt=1, description="rise time lower fraction")
    rise_high: float = Field(0.9, gt=0, le=1, description="rise time upper fraction")
    settle_band: float = Field(0.02, gt=0, lt=1, description="settling band, relative")
    settle_hold: float = Field(
        1.0, ge=0, allow_inf_nan=False,
        description="a settled response stays in the band at least this long before the end [s]",
    )
    relative_to: Literal["final", "reference"] = Field(
        "final", description="fractions of the final value or of the reference amplitude")
    final_window: float = Field(
        0.0, ge=0, allow_inf_nan=False,
        description="steady state: the mean over this final window [s]; 0 = the last sample")

    @model_validator(mode="after")
    def _ordered(self) -> "Metrics":
        if self.rise_low >= self.rise_high:
            raise ValueError("metrics.rise_low: must be below metrics.rise_high")
        return self


class SimParams(BaseModel):
    """All parameters of one closed-loop simulation of Figure 1."""

    model_config = _STRICT
    plant: Plant = Plant()
    friction: Friction = Friction()
    controller: Controller = Controller()
    reference: Reference = Reference()
    observer: Observer = Observer()
    predictor: Predictor = Predictor()
    measurement: Measurement = Measurement()
    solver: Solver = Solver()

    @model_validator(mode="after")
    def _grid(self) -> "SimParams":
        s = self.solver
        if s.horizon < s.step:
            raise ValueError(
                f"solver.horizon: {s.horizon:g} is shorter than one step "
                f"(solver.step = {s.step:g})"
            )
        if s.horizon + 0.5 * s.step == s.horizon:  # the RK4 midpoint stage would not move
            raise ValueError(
                f"solver.step: {s.step:g} s is too small to advance time in floating point "
                f"(t = {s.horizon:g} + step/2 rounds to {s.horizon:g}); the limit is "
                f"{MAX_STEPS:.0e} steps per run"
            )
        if s.horizon / s.step > MAX_STEPS:
            raise ValueError(
                f"solver.horizon: {s.horizon:g} s at solver.step = {s.step:g} s is "
                f"{s.horizon / s.step:.3g} steps, above the limit of {MAX_STEPS:.0e} steps "
                "per run; use a larger step or a shorter horizon"
            )
        if not _is_multiple(s.horizon, s.step):
            raise ValueError(
                f"solver.step: {s.step:g} must divide solver.horizon = {s.horizon:g}"
            )
        if not _is_multiple(s.log_interval, s.step):
            raise ValueError(
                f"solver.log_interval: {s.log_interval:g} must be a multiple of "
                f"solver.step = {s.step:g}"
            )
        if s.horizon / s.log_interval > MAX_LOG_ROWS:
            raise ValueError(
                f"solver.log_interval: {s.horizon / s.log_interval:.3g} logged rows exceed "
                f"the limit of {MAX_LOG_ROWS:.0e}; use a longer log interval or a shorter horizon"
            )
        longest = max(self.measurement.delay, self.assumed_delay)
        if longest / s.step > MAX_DELAY_STEPS:
            raise ValueError(
                f"measurement.delay: {longest:g} s is {longest / s.step:.3g} steps, above the "
                f"limit of {MAX_DELAY_STEPS:.0e} steps of the delay line"
            )
        for name, d in (("measurement.delay", self.measurement.delay),
                        ("controller.assumed_delay", self.controller.assumed_delay)):
            if d is not None and 0 < d < s.step:
                raise ValueError(
                    f"{name}: {d:g} is shorter than solver.step = {s.step:g}; "
                    "allowed: 0 or at least one step"
                )
        return self

    @property
    def assumed_delay(self) -> float:
        """The delay the Smith models and the predictor use (the true one unless set)."""
        d = self.controller.assumed_delay
        return self.measurement.delay if d is None else d


#: Relative tolerance under which a ratio of two durations counts as a whole number: it
#: absorbs the rounding of decimal inputs (0.3 / 1e-4 = 2999.9999999999995 in binary).
WHOLE_TOL = 1e-9


def steps(seconds: float, h: float) -> float:
    """seconds/h in steps of h, snapped to the nearest integer when it is one up to
    rounding (WHOLE_TOL); fractional otherwise (a delay need not be whole steps)."""
    q = seconds / h
    r = round(q)
    return float(r) if abs(q - r) <= WHOLE_TOL * max(1.0, q) else q


def _is_multiple(a: float, b: float) -> bool:
    q = steps(a, b)
    return q.is_integer() and q >= 1


#: The section of the metric conventions in configs and rows.
METRICS_SECTION = "metrics"


def make_params(overrides: dict[str, Any] | None = None, *, source: str = "parameters") -> SimParams:
    """Build validated parameters from nested or dotted overrides of the Table 1 defaults.

    ``make_params({"observer.k": 5, "measurement": {"delay": 0.2}})``
    """
    tree = nest(overrides or {})
    if METRICS_SECTION in tree:
        names = ", ".join(f"{METRICS_SECTION}.{k}" for k in tree[METRICS_SECTION]) \
            if isinstance(tree[METRICS_SECTION], dict) else METRICS_SECTION
        raise ParameterError(
            f"{source}: {names}: metric conventions are not simulation parameters; "
            "pass them to fcomp.sim.metrics.result_metrics (fcomp.model.params.make_metrics)"
        )
    try:
        return SimParams.model_validate(tree)
    except ValidationError as exc:
        raise ParameterError(format_validation_error(exc, source, model=SimParams)) from None


def make_metrics(overrides: dict[str, Any] | None = None, *,
                 source: str = "parameters") -> Metrics:
    """Metric conventions from ``{"settle_band": 0.01}`` or ``{"metrics.settle_band": 0.01}``."""
    tree = nest(overrides or {})
    tree = tree.get(METRICS_SECTION, tree) if set(tree) <= {METRICS_SECTION} else tree
    try:
        return Metrics.model_validate(tree)
    except ValidationError as exc:
        raise ParameterError(
            format_validation_error(exc, source, prefix=METRICS_SECTION, model=Metrics)
        ) from None


def split_metrics(flat: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """Dotted overrides split into (simulation parameters, metric conventions)."""
    sim = {k: v for k, v in flat.items() if k.split(".")[0] != METRICS_SECTION}
    met = {k: v for k, v in flat.items() if k.split(".")[0] == METRICS_SECTION}
    return sim, met


def run_hash(params: SimParams) -> str:
    """A run's identity: the hash of its normalized simulation parameters (canonical JSON
    of every field) and of the fcomp version, so that results of another version are never
    reused by a resume. Metric conventions are not part of it: changing them re-measures
    the stored responses instead of re-simulating."""
    from fcomp import __version__

    tree = {"params": params.model_dump(mode="json"), "fcomp": __version__}
    module = source_digest(params.friction.model)
    if module:  # a friction model of one's own: its text is part of what ran
        tree["friction_module"] = module
    canon = json.dumps(tree, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canon.encode()).hexdigest()[:16]


def metrics_hash(conventions: Metrics) -> str:
    """The identity of a set of metric conventions (stored with each measured row)."""
    canon = json.dumps(conventions.model_dump(mode="json"), sort_keys=True)
    return hashlib.sha256(canon.encode()).hexdigest()[:16]


def nest(flat: dict[str, Any]) -> dict[str, Any]:
    """Turn ``{"a.b": 1, "c": {"d": 2}}`` into a nested dict (dotted keys split)."""
    out: dict[str, Any] = {}
    for key, value in flat.items():
        parts = key.split(".")
        node = out
        for p in parts[:-1]:
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                raise ParameterError(f"{key}: '{p}' is a value, not a section")
        if isinstance(value, dict):
            value = nest(value)
            existing = node.get(parts[-1])
            if isinstance(existing, dict):
                existing.update(value)
                continue
        node[parts[-1]] = value
    return out


def flatten(params: SimParams | Metrics) -> dict[str, Any]:
    """Dotted-name view of every field of a SimParams, or of a Metrics (``metrics.*``): the
    columns of a metrics row."""
    if isinstance(params, Metrics):
        return {f"{METRICS_SECTION}.{name}": value for name, value in params}
    out: dict[str, Any] = {}
    for section, model in params:
        for name, value in model:
            out[f"{section}.{name}"] = value
    return out


def field_names() -> list[str]:
    """All valid dotted parameter names (simulation and metric conventions), for configs,
    error messages and docs."""
    sim = [
        f"{section}.{name}"
        for section, info in SimParams.model_fields.items()
        for name in info.annotation.model_fields  # type: ignore[union-attr]
    ]
    return sim + [f"{METRICS_SECTION}.{name}" for name in Metrics.model_fields]


def int_field_names() -> set[str]:
    """Dotted names of the parameters whose values are integers (measurement.seed): their
    columns hold integers, null where the parameter does not act."""
    out = set()
    for section, model in (*((s, i.annotation) for s, i in SimParams.model_fields.items()),
                           (METRICS_SECTION, Metrics)):
        for name, info in model.model_fields.items():  # type: ignore[union-attr]
            kinds = typing.get_args(info.annotation) or (info.annotation,)
            if int in kinds and bool not in kinds:
                out.add(f"{section}.{name}")
    return out


def text_field_names() -> set[str]:
    """Dotted names of the parameters whose values are names (their columns hold text)."""
    out = set()
    for section, model in (*((s, i.annotation) for s, i in SimParams.model_fields.items()),
                           (METRICS_SECTION, Metrics)):
        for name, info in model.model_fields.items():  # type: ignore[union-attr]
            if info.annotation is str or typing.get_origin(info.annotation) is Literal:
                out.add(f"{section}.{name}")
    return out
