"""fcomp: adaptive friction compensation for mechanical systems with measurement delay.

A reproduction and experiment runner for the closed loop of Odabas and Morgul's paper
(Figure 1): a mass with friction, delayed measurements, Smith-predictor controllers, a
generalized Friedland-Park observer and velocity predictors.

``import fcomp`` is cheap: the names below load their modules (numba, pydantic) on first
use, so that the command line starts without compiling or importing the kernel.
"""

from __future__ import annotations

import importlib

#: Public names and the modules that define them, imported on first access.
_LAZY = {
    "ParameterError": "fcomp.errors",
    "SimParams": "fcomp.model.params",
    "make_params": "fcomp.model.params",
    "SimResult": "fcomp.sim.simulate",
    "simulate": "fcomp.sim.simulate",
}

__all__ = [*_LAZY, "__version__"]


def _version() -> str:
    """The installed distribution's version; pyproject.toml is the one place it is written."""
    from importlib import metadata

    try:
        return metadata.version("fcomp")
    except metadata.PackageNotFoundError:  # a source tree that was never installed
        return "0+unknown"


def __getattr__(name: str):
    if name == "__version__":  # importlib.metadata costs 40 ms: read when shown
        value = _version()
    elif name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
    else:
        raise AttributeError(f"module 'fcomp' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY})
