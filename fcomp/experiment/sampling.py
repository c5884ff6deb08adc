"""Sampled sweep axes: a parameter drawn from a distribution instead of listed values.

In a ``[[sweep]]`` block an axis may be a distribution, ``"friction.Fc" = { uniform =
[3.6, 4.4] }``, when the block also sets ``samples`` (how many draws) and ``seed``. The
block's runs are then its listed axes' cartesian product times the samples: draw i of
every sampled axis goes into run i of each combination of listed values, so every
combination (a predictor, a gain) meets the same plants. A run's draw number is its label
``sample`` (fcomp.experiment.layout.SAMPLE); the drawn values are its parameters.

Draws are made when the config is loaded, in the driver, never in a worker: the same seed
gives the same runs whatever the number of workers or the backend. Each axis has its own
random stream, from the seed and the axis name (numpy's SeedSequence with the name's CRC32
as spawn key), so adding an axis does not change the draws of the others, and raising
``samples`` keeps the first draws (runs already on disk are reused).
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass
from typing import Any

import numpy as np

from fcomp.errors import ParameterError

#: Keys of a [[sweep]] block that are settings of its sampling, not axes.
BLOCK_KEYS = ("samples", "seed")

#: Distribution name -> (meaning of its two numbers, numpy Generator method).
DISTRIBUTIONS = {
    "uniform": ("[low, high]", "uniform"),
    "normal": ("[mean, std]", "normal"),
    "loguniform": ("[low, high], 0 < low", "uniform"),  # uniform in ln(value)
}


@dataclass(frozen=True)
class Distribution:
    """One sampled axis: a distribution name of DISTRIBUTIONS and its two numbers."""

    kind: str
    a: float
    b: float

    def draw(self, rng: np.random.Generator, n: int) -> np.ndarray:
        if self.kind == "loguniform":
            return np.exp(rng.uniform(math.log(self.a), math.log(self.b), n))
        return getattr(rng, DISTRIBUTIONS[self.kind][1])(self.a, self.b, n)

    @property
    def mean(self) -> float:
        """The distribution's mean (for tests and reports)."""
        if self.kind == "loguniform":
            return (self.b - self.a) / math.log(self.b / self.a)
        return (self.a + self.b) / 2 if self.kind == "uniform" else self.a

    @property
    def variance(self) -> float:
        if self.kind == "uniform":
            return (self.b - self.a) ** 2 / 12
        if self.kind == "normal":
            return self.b**2
        second = (self.b**2 - self.a**2) / (2 * math.log(self.b / self.a))
        return second - self.mean**2


def is_sampled(value: Any) -> bool:
    """An axis value that is a distribution spec rather than a list of values."""
    return isinstance(value, dict)


def parse(spec: dict, where: str) -> Distribution:
    """``{uniform = [a, b]}`` and the like; anything else is a ParameterError at ``where``."""
    allowed = ", ".join(f"{k} = {v[0]}" for k, v in DISTRIBUTIONS.items())
    if len(spec) != 1 or next(iter(spec)) not in DISTRIBUTIONS:
        raise ParameterError(f"{where}: a sampled axis is one distribution; allowed: {allowed}")
    kind, args = next(iter(spec.items()))
    if (not isinstance(args, list) or len(args) != 2
            or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in args)
            or not all(math.isfinite(x) for x in args)):
        raise ParameterError(f"{where}: {kind} needs two finite numbers {DISTRIBUTIONS[kind][0]} "
                             f"(got {args!r})")
    a, b = (float(x) for x in args)
    if kind in ("uniform", "loguniform") and not a < b:
        raise ParameterError(f"{where}: {kind} needs low < high (got {args!r})")
    if kind == "loguniform" and a <= 0:
        raise ParameterError(f"{where}: loguniform needs 0 < low (got {args!r})")
    if kind == "normal" and b < 0:
        raise ParameterError(f"{where}: normal needs std >= 0 (got {args!r})")
    return Distribution(kind, a, b)


@dataclass(frozen=True)
class Block:
    """A [[sweep]] block split into its listed axes and its sampled ones."""

    listed: dict[str, list]
    sampled: dict[str, Distribution]
    samples: int
    seed: int


def split_block(block: dict[str, Any], where: str) -> Block:
    """The listed and sampled axes of a block, with its ``samples`` and ``seed`` (checked:
    both are needed with a sampled axis, and mean nothing without one)."""
    listed = {k: v for k, v in block.items() if k not in BLOCK_KEYS and not is_sampled(v)}
    sampled = {k: parse(v, f"{where}.{k}") for k, v in block.items()
               if k not in BLOCK_KEYS and is_sampled(v)}
    settings = {k: block[k] for k in BLOCK_KEYS if k in block}
    if not sampled:
        if settings:
            raise ParameterError(f"{where}: {', '.join(settings)} without a sampled axis "
                                 "(an axis such as { uniform = [low, high] })")
        return Block(listed, {}, 1, 0)
    for key in BLOCK_KEYS:
        value = settings.get(key)
        if not isinstance(value, int) or isinstance(value, bool) or value < (1 if key == "samples" else 0):
            need = "a positive integer" if key == "samples" else "an integer >= 0"
            raise ParameterError(f"{where}.{key}: a block with sampled axes needs {key} = "
                                 f"{need} (got {value!r})")
    return Block(listed, sampled, settings["samples"], settings["seed"])


def stream(seed: int, axis: str) -> np.random.Generator:
    """The random stream of one sampled axis: from the seed and the axis name only."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(zlib.crc32(axis.encode()),)))


def draw(block: Block) -> dict[str, list[float]]:
    """``samples`` draws of each sampled axis of a block, as Python floats."""
    return {axis: [float(v) for v in dist.draw(stream(block.seed, axis), block.samples)]
            for axis, dist in block.sampled.items()}


__all__ = ["BLOCK_KEYS", "DISTRIBUTIONS", "Distribution", "Block", "is_sampled", "parse",
           "split_block", "draw", "stream"]
