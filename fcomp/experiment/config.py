"""Experiment configs: a TOML file -> validated runs.

A config (docs/configs.md has the full format and a worked example) holds

- ``name``, ``description`` and optionally ``paper_table`` (2 or 3) to compare against;
- ``[base]``: overrides of the Table 1 defaults, any parameter of fcomp.model.params;
- ``[cases.NAME]``: named parameter presets, chosen by the ``case`` axis (the paper's rows);
- ``[[sweep]]``: one or more blocks of axes; each block is a cartesian product and the runs
  are the union of the blocks (a row without an observer does not multiply by k); an axis
  may be a distribution, with ``samples`` and ``seed`` in its block (fcomp.experiment.sampling);
- ``[[override]]``: per-cell overrides, ``where`` = axis values, ``set`` = parameters (the
  paper's N footnotes);
- ``[table]``: the layout of the paper-style table (rows, column axis, metrics;
  fcomp.experiment.table);
- ``[plot]``: what ``fcomp plot`` draws of a figure config (checked by fcomp.report.plot).

A run's ``metrics.*`` values are its metric conventions, kept apart from its simulation
parameters (fcomp.model.params): they are not part of the run's identity.

The configs shipped with fcomp (the top-level configs/ folder, installed as the package
``fcomp.configs``) can be named instead of given as a path: :func:`resolve` turns
``table3`` into the installed table3.toml, :func:`shipped` lists them.

Every problem raises :class:`fcomp.errors.ParameterError` with one line naming the file and
the key.
"""

from __future__ import annotations

import itertools
import json
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from fcomp.errors import ParameterError, lower_first, nearest
from fcomp.model.params import (MAX_RUNS, Metrics, SimParams, field_names, make_metrics,
                                make_params, run_hash, split_metrics)
from fcomp.model.registry import METRIC_NAMES
from fcomp.model.relevance import acting
from fcomp.experiment.sampling import BLOCK_KEYS, Block, draw, split_block
from fcomp.experiment.layout import CASE, SAMPLE, TableLayout, check_cells


class Override(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    where: dict[str, Any]
    set: dict[str, Any]


class Mark(BaseModel):
    """A value marked on a figure: ``panel``'s signal of the run(s) matching ``where`` (axis
    values) at each instant of ``at``, labelled ``name`` (matplotlib mathtext, x_{ss} say)
    with the sign of the value as superscript."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    where: dict[str, Any]
    panel: str
    name: str
    at: tuple[float, ...] = Field(min_length=1)


class PlotSpec(BaseModel):
    """What ``fcomp plot`` draws: one panel per entry of ``panels``, one line per run."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    panels: tuple[str, ...] = ("x",)  # log columns, or "r-x" for the tracking error
    ylabels: tuple[str, ...] = ()
    t_max: float | None = Field(None, gt=0)
    title: str = ""
    legend: tuple[str, ...] = ()  # parameter names shown in the legend
    mark: tuple[Mark, ...] = ()


class ConfigFile(BaseModel):
    """The top level of a config file."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    name: str = Field(pattern=r"^[A-Za-z0-9_][A-Za-z0-9_.-]*$")
    description: str = ""
    paper_table: int | None = Field(None, ge=2, le=3)
    base: dict[str, Any] = {}
    cases: dict[str, dict[str, Any]] = {}
    sweep: list[dict[str, Any]] = Field([{}], min_length=1)
    override: list[Override] = []
    table: TableLayout = TableLayout()
    plot: PlotSpec | None = None


@dataclass(frozen=True)
class Run:
    """One simulation of a sweep: its axis labels, its parameters, the hash of those (its
    identity, fcomp.model.params.run_hash) and the conventions its response is measured by."""

    labels: dict[str, Any]
    params: SimParams
    run_hash: str
    metrics: Metrics = Metrics()


@dataclass(frozen=True)
class Experiment:
    """A loaded, validated config and the runs it expands to."""

    name: str
    source: str  # the file's text, kept in the Parquet metadata
    path: str
    spec: ConfigFile
    runs: tuple[Run, ...] = field(repr=False)

    @property
    def axes(self) -> list[str]:
        seen: list[str] = []
        for block in self.spec.sweep:
            seen += [a for a in block if a not in seen and a not in BLOCK_KEYS]
        return seen


def shipped() -> dict[str, Path]:
    """The configs shipped with fcomp, by name: ``table3``, ``sweeps/sensitivity``, ..."""
    from importlib import resources

    root = Path(str(resources.files("fcomp.configs")))
    return {p.relative_to(root).with_suffix("").as_posix(): p
            for p in sorted(root.rglob("*.toml"))}


def resolve(config: str | Path) -> Path:
    """The file of a config given as a path, or as the name of a shipped config (its path
    below configs/ without .toml, or its file name when that is unique). An existing file
    wins over a shipped name."""
    path = Path(config)
    if path.is_file():
        return path
    known = shipped()
    name = path.as_posix().removesuffix(".toml")
    if name in known:
        return known[name]
    by_stem = [p for n, p in known.items() if n.rsplit("/", 1)[-1] == name]
    if len(by_stem) == 1:
        return by_stem[0]
    if path.exists():
        raise ParameterError(f"{config}: not a config file (a directory?)")
    raise ParameterError(
        f"{config}: no such config file, and no shipped config of that name; shipped: "
        f"{', '.join(known)} (fcomp configs lists them)"
    )


def load(path: str | Path, base: dict[str, Any] | None = None,
         sweep: dict[str, list[Any]] | None = None) -> Experiment:
    """Read, validate and expand a TOML experiment config. ``base``: dotted parameter names
    whose values replace (or join) the config's [base], for a variant of the same
    experiment (another solver step, say); the stored config text says so in a comment.
    ``sweep``: dotted parameter names whose values replace a sweep axis or add one
    (``fcomp sweep --sweep``, fcomp.experiment.multirun). ``path`` may name a shipped config
    (:func:`resolve`)."""
    path = resolve(path)
    where = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ParameterError(f"{where}: cannot read config ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise ParameterError(
            f"{where}: not UTF-8 text (byte {exc.object[exc.start]:#04x} at offset {exc.start}); "
            "TOML files are UTF-8"
        ) from None
    from fcomp.experiment.overrides import toml_loads

    try:
        raw = toml_loads(text, where)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{where}: TOML syntax error: {exc}") from None
    if base:
        blocks = raw.get("sweep", [])
        axes = {a for b in ([blocks] if isinstance(blocks, dict) else blocks)
                if isinstance(b, dict) for a in b}
        for key in base:
            if key in axes:
                raise ParameterError(
                    f"{where}: {key}: is a sweep axis, whose values would replace a [base] "
                    f"value; pick them with --only {key}=VALUE instead"
                )
        raw["base"] = {**raw.get("base", {}), **base}
        text += f"\n# [base] replaced by config.load(base=...): {json.dumps(base)}\n"
    if sweep:
        from fcomp.experiment.multirun import resweep

        raw, text = resweep(raw, text, sweep, where, from_dict, base)
    return from_dict(raw, source=text, where=where, unused_overrides=bool(sweep))


def from_dict(raw: dict[str, Any], source: str = "", where: str = "<config>",
              unused_overrides: bool = False) -> Experiment:
    """Validate a parsed config and expand it into runs; an [[override]] that matches no
    run is an error, unless ``unused_overrides`` (axes changed by --sweep)."""
    if isinstance(raw.get("sweep"), dict):
        raw = {**raw, "sweep": [raw["sweep"]]}
    try:
        spec = ConfigFile.model_validate(raw)
    except ValidationError as exc:
        raise ParameterError(_top_level_message(exc, where)) from None
    _check_layout(spec, where)
    runs = tuple(_expand(spec, where, unused_overrides))
    return Experiment(spec.name, source, where, spec, runs)


_SECTIONS = {"table": TableLayout, "override": Override, "plot": PlotSpec}


def _top_level_message(exc: ValidationError, where: str) -> str:
    errors = exc.errors()
    # a misspelled key shows up twice: as an unknown key and as a missing one; name the typo
    err = next((e for e in errors if e["type"] == "extra_forbidden"), errors[0])
    loc = "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in err["loc"]).lstrip(".")
    if err["type"] == "extra_forbidden":
        key = str(err["loc"][-1])
        section = _SECTIONS.get(str(err["loc"][0])) if len(err["loc"]) > 1 else ConfigFile
        valid = list(section.model_fields) if section else []
        return f"{where}: unknown key '{loc}'{nearest(key, valid)}"
    if err["type"] == "missing":
        return f"{where}: {loc}: required key is missing"
    got = repr(err.get("input"))
    got = got if len(got) <= 60 else got[:57] + "..."
    return f"{where}: {loc}: {lower_first(err['msg'])} (got {got})"


def _check_layout(spec: ConfigFile, where: str) -> None:
    for m in spec.table.metrics:
        if m not in METRIC_NAMES:
            raise ParameterError(
                f"{where}: table.metrics: unknown metric '{m}'; allowed: {', '.join(METRIC_NAMES)}"
            )
    valid = [CASE, *field_names()]
    for name in (*spec.table.rows, spec.table.columns):
        if name not in valid:
            raise ParameterError(f"{where}: table: unknown parameter '{name}'{nearest(name, valid)}")


def _flat_keys(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flat_keys(v, key + "."))
        else:
            out[key] = v
    return out


def _check_names(keys: list[str], where: str, context: str, axis: bool = False) -> None:
    """Unknown parameter names; ``axis`` adds ``case``, which sweep axes and override
    conditions may also name."""
    valid = field_names() + [CASE] if axis else field_names()
    for key in keys:
        if key not in valid:
            raise ParameterError(f"{where}: {context}: unknown key '{key}'{nearest(key, valid)}")


def _compose(base: dict[str, Any], cases: dict[str, dict[str, Any]],
             overrides: list[tuple[dict[str, Any], dict[str, Any]]],
             labels: dict[str, Any]) -> tuple[dict[str, Any], list[int]]:
    """The dotted parameters of the run at ``labels`` (axis values, the case among them),
    in the order of precedence: [base], the case preset, the axis values, the matching
    [[override]] blocks in file order; and the indices of the blocks that matched."""
    flat = dict(base)
    if CASE in labels:
        flat.update(cases[labels[CASE]])
    flat.update({k: v for k, v in labels.items() if k not in (CASE, SAMPLE)})
    matched = [i for i, (cond, _) in enumerate(overrides)
               if all(labels.get(k, _MISSING) == v for k, v in cond.items())]
    for i in matched:
        flat.update(overrides[i][1])
    return flat, matched


def _expand(spec: ConfigFile, where: str, unused_overrides: bool = False) -> list[Run]:
    base = _flat_keys(spec.base)
    _check_names(list(base), where, "base")
    cases = {name: _flat_keys(c) for name, c in spec.cases.items()}
    for name, c in cases.items():
        _check_names(list(c), where, f"cases.{name}")
    overrides = [(o.where, _flat_keys(o.set)) for o in spec.override]
    for i, (cond, sets) in enumerate(overrides):
        _check_names(list(cond), where, f"override[{i}].where", axis=True)
        _check_names(list(sets), where, f"override[{i}].set")
    blocks = [split_block(block, f"{where}: sweep[{b}]") for b, block in enumerate(spec.sweep)]
    _check_count(blocks, where)
    all_axes = {a for blk in blocks for a in blk.listed}
    sampled = {a for blk in blocks for a in blk.sampled}
    for name in (*spec.table.rows, spec.table.columns):
        if name in sampled:
            raise ParameterError(f"{where}: table: '{name}' is a sampled axis (the default "
                                 "column is measurement.delay); set [table] rows and columns "
                                 "to listed axes or fixed parameters")
    for i, (cond, _) in enumerate(overrides):
        for key in cond:
            if key in sampled and key not in all_axes:
                raise ParameterError(f"{where}: override[{i}].where: '{key}' is a sampled axis; "
                                     "where matches listed values only")
            if key not in all_axes:
                raise ParameterError(
                    f"{where}: override[{i}].where: '{key}' is not a sweep axis; "
                    f"axes: {', '.join(sorted(all_axes)) or '(none)'}"
                )
    used = [0] * len(overrides)
    runs: list[Run] = []
    seen: dict[str, dict[str, Any]] = {}
    for b, blk in enumerate(blocks):
        block, axes = blk.listed, list(blk.listed)
        for axis in [*axes, *blk.sampled]:
            _check_names([axis], where, f"sweep[{b}]", axis=True)
        if CASE in blk.sampled:
            raise ParameterError(f"{where}: sweep[{b}].case: the case cannot be sampled")
        for axis in axes:
            if not isinstance(block[axis], list) or not block[axis]:
                raise ParameterError(f"{where}: sweep[{b}].{axis}: an axis needs a non-empty list")
            for value in block[axis]:
                if isinstance(value, (dict, list)) or (axis == CASE and not isinstance(value, str)):
                    raise ParameterError(
                        f"{where}: sweep[{b}].{axis}: {value!r} is not a single value"
                        + (" (case values are names from [cases])" if axis == CASE else "")
                    )
        for labels in _block_labels(blk):
            if CASE in labels and labels[CASE] not in cases:
                raise ParameterError(
                    f"{where}: sweep[{b}].case: unknown case {labels[CASE]!r}; "
                    f"allowed: {', '.join(cases) or '(none defined in [cases])'}"
                )
            flat, matched = _compose(base, cases, overrides, labels)
            for i in matched:
                used[i] += 1
            label_text = ", ".join(f"{k}={v}" for k, v in labels.items())
            source = f"{where}: run [{label_text}]"
            sim, met = split_metrics(flat)
            params = make_params(sim, source=source)
            h = run_hash(params)
            if h in seen:
                raise ParameterError(
                    f"{where}: duplicate run: [{label_text}] has the same simulation "
                    f"parameters as [{', '.join(f'{k}={v}' for k, v in seen[h].items())}]"
                    + (" (metrics.* are conventions of the measurement, not of the run: "
                       "measure again with another [base] instead)" if met else "")
                )
            seen[h] = labels
            runs.append(Run(labels, params, h, make_metrics(met, source=source)))
    for i, n in enumerate(used):
        if n == 0 and not unused_overrides:
            raise ParameterError(f"{where}: override[{i}].where: matches no run of the sweep")
    check_cells(((r.labels, acting(r.params)) for r in runs), spec.table, where)
    return runs


_MISSING = object()


def _count(n: int) -> str:
    """A count as a person reads it: 1,000,000,000, or about 10^4000 for a huge one."""
    return f"{n:,}" if n < 10**15 else f"about 10^{int(n.bit_length() * 0.30103)}"


def _check_count(blocks: list[Block], where: str) -> None:
    """Refuse, before any run is made, a config of more than MAX_RUNS runs, naming the
    block's samples (or the block) that goes beyond it."""
    total = 0
    for b, blk in enumerate(blocks):
        n = blk.samples
        for values in blk.listed.values():
            n *= len(values) if isinstance(values, list) else 1
        total += n
        if blk.samples > MAX_RUNS:
            key, what = f"sweep[{b}].samples", f"{_count(blk.samples)} draws"
        elif total > MAX_RUNS:
            key, what = f"sweep[{b}]", f"{_count(total)} runs with the blocks before it"
        else:
            continue
        raise ParameterError(f"{where}: {key}: {what}, above the limit of {MAX_RUNS:.0e} "
                             "runs per config (fcomp.model.params.MAX_RUNS)")


def _block_labels(blk: Block):
    """The labels of a block's runs: its listed axes' cartesian product, the first axis
    varying slowest; with sampled axes, each combination once per draw (label SAMPLE)."""
    draws = draw(blk)
    for values in itertools.product(*blk.listed.values()):
        for i in range(blk.samples):
            labels = dict(zip(blk.listed, values))
            if draws:
                labels.update({axis: values_[i] for axis, values_ in draws.items()})
                labels[SAMPLE] = i
            yield labels


def single(path: str | Path | None, sets: dict[str, Any],
           case: str | None = None) -> tuple[SimParams, Metrics]:
    """Parameters and metric conventions of ``fcomp run``: the config's [base] (if any)
    plus dotted overrides (fcomp.experiment.overrides.parse_sets).

    With a config, ``case`` picks a [cases] preset and the ``sets`` that name a sweep axis
    act as that axis's value, so that the run is the config's table cell with its
    [[override]] blocks applied (the cell need not be one the config sweeps); the other
    ``sets`` have the last word, over the case and the overrides."""
    if path is None:
        if case is not None:
            raise ParameterError("--case: needs a config that defines [cases]")
        flat, where = dict(sets), "--set"
    else:
        exp = load(path)
        where = f"{exp.path} with --set" if sets else exp.path
        cases = {name: _flat_keys(c) for name, c in exp.spec.cases.items()}
        if case is not None and case not in cases:
            raise ParameterError(f"{exp.path}: --case: unknown case {case!r}; "
                                 f"allowed: {', '.join(cases) or '(none defined in [cases])'}")
        axes = set(exp.axes)
        labels = ({CASE: case} if case is not None else {}) | {
            k: v for k, v in sets.items() if k in axes}
        overrides = [(o.where, _flat_keys(o.set)) for o in exp.spec.override]
        flat, _ = _compose(_flat_keys(exp.spec.base), cases, overrides, labels)
        flat.update({k: v for k, v in sets.items() if k not in axes})
    sim, met = split_metrics(flat)
    return make_params(sim, source=where), make_metrics(met, source=where)


__all__ = ["Experiment", "Run", "load", "from_dict", "single", "resolve", "shipped"]
