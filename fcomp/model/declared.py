"""The declarations of a package of blocks: one module per named choice (a friction model,
an observer function g, a sign of the compensation, a reference signal, a velocity
predictor, a step method), each defining one declaration under a name its package sets."""

from __future__ import annotations

import importlib
import pkgutil
from typing import Iterable


def declared(package: str, path: Iterable[str], attribute: str) -> tuple:
    """The ``attribute`` of every module of ``package`` (whose ``__path__`` is ``path``) but
    those whose names start with "_", sorted by their ``code``. Each declares the name of
    its own module, which is the name a config gives."""
    found = []
    for info in pkgutil.iter_modules(path):
        if not info.name.startswith("_"):
            decl = getattr(importlib.import_module(f"{package}.{info.name}"), attribute)
            assert decl.name == info.name, f"{package}.{info.name} declares {decl.name!r}"
            found.append(decl)
    return tuple(sorted(found, key=lambda d: d.code))
