"""The friction models, one module each: the only place a model is declared.

Each module of this package (none, coulomb, coulomb_viscous, lugre, stick_slip, dahl)
defines ``MODEL``, a :class:`FrictionModel`: its name and kernel code, the parameters it
uses and brings, whether the mass can stick under it and at which level, and its laws.
Everything else is derived from :data:`MODELS`: the registry's names and codes
(fcomp.model.registry.FRICTION), the ``friction.*`` fields of a config
(fcomp.model.params.Friction), the parameters that act on a run (fcomp.model.relevance),
the compiled dispatch of the kernels (fcomp.sim.blocks.friction), the expected cost of a
run (fcomp.sweep.backends), the golden logs and the tests' parametrisation. Adding a model
is adding a module here (docs/model.md, "Adding a friction model").

The same kind of module outside the package runs when a config names it by its module
path (``"friction.model" = "mymodels.dahl"``): :func:`resolve` imports it, which runs its
code, as Hydra's ``_target_`` does. Its kernel code is one of :data:`OUTSIDE_CODES`, by
how it sticks; the code it declares is not used.
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import os
import sys
from pathlib import Path

from fcomp.model.declared import declared
from fcomp.model.friction._spec import FrictionModel, sgn

#: Every friction model, by code.
MODELS: tuple[FrictionModel, ...] = declared(__name__, __path__, "MODEL")
#: name -> model.
BY_NAME = {m.name: m for m in MODELS}

#: The kernel codes of a model from a module outside the package, by what the event method
#: needs to know of it as a constant of the compiled code: whether it sticks (at Fc or at
#: Fs) or carries a bristle state (fcomp.sim.blocks.friction). Far from the built-in codes.
OUTSIDE_CODES = {"plain": 56, "Fc": 57, "Fs": 58, "bristle": 59}


def is_outside(name: str) -> bool:
    """Whether ``name`` is a module path rather than a built-in model's name."""
    return name not in BY_NAME


def resolve(name: str) -> FrictionModel:
    """The model a config's ``friction.model`` names: a built-in, or the ``MODEL`` of the
    module at that path (:func:`outside`)."""
    model = BY_NAME.get(name)
    return model if model is not None else outside(name)


@functools.lru_cache(maxsize=None)
def outside(path: str) -> FrictionModel:
    """The ``MODEL`` of the module ``path`` (``mymodels.dahl``), importable from sys.path
    or from the current directory. Importing it runs its code. Raises ValueError, with one
    line that says why, when it cannot be imported, defines no FrictionModel, declares a
    model that can stick without its slide law, or brings parameters of its own (a model
    outside fcomp reads the friction.* parameters that fcomp's models declare)."""
    if os.getcwd() not in sys.path and "" not in sys.path:
        sys.path.append(os.getcwd())
    try:
        module = importlib.import_module(path)
    except Exception as exc:  # any failure of the user's module is one line, not a traceback
        detail = str(exc).splitlines()[0] if str(exc) else ""
        raise ValueError(f"friction.model: cannot import the module '{path}' "
                         f"({type(exc).__name__}: {detail})") from None
    model = getattr(module, "MODEL", None)
    if not isinstance(model, FrictionModel):
        raise ValueError(f"friction.model: the module '{path}' defines no MODEL = "
                         "FrictionModel(...) (docs/model.md, \"Adding a friction model\")")
    if model.static is not None and model.slide is None:
        raise ValueError(f"friction.model: the module '{path}' declares a model that can "
                         "stick (static) without its slide law")
    if model.fields:
        raise ValueError(f"friction.model: the module '{path}' declares parameters of its own "
                         f"({', '.join(model.fields)}); a model outside fcomp reads only the "
                         "friction.* parameters fcomp has")
    return model


def kernel_code(name: str) -> int:
    """The code the kernels branch on for the model ``name``: a built-in's own, or one of
    :data:`OUTSIDE_CODES`."""
    model = resolve(name)
    if not is_outside(name):
        return model.code
    return OUTSIDE_CODES["bristle" if model.bristle else model.static or "plain"]


def source_digest(name: str) -> str:
    """SHA-256 of the text of the module of an outside model (part of its runs' identity,
    so that a run is simulated again after its module changed); "" for a built-in."""
    if not is_outside(name):
        return ""
    outside(name)
    return hashlib.sha256(Path(sys.modules[name].__file__).read_bytes()).hexdigest()


__all__ = ["FrictionModel", "MODELS", "BY_NAME", "OUTSIDE_CODES", "sgn", "is_outside",
           "resolve", "outside", "kernel_code", "source_digest"]
