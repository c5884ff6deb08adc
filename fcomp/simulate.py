"""The library entry point: validated parameters in, a time-series result out.

:func:`simulate` packs a :class:`~fcomp.params.SimParams` into the tuple of scalars the
compiled kernel reads (fcomp.packing), runs it and wraps the log in a :class:`SimResult`.
A run that diverges is a result with ``status == "diverged"``, not an exception.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fcomp import kernel
from fcomp.registry import METHOD
from fcomp.packing import LOG_COLUMNS, NLOG, initial_state, log_rows, pack
from fcomp.params import SimParams, make_params
from fcomp.registry import STATUS_NAMES


@dataclass(frozen=True)
class SimResult:
    """Time series of one run (columns of fcomp.packing.LOG_COLUMNS) and how it ended."""

    params: SimParams
    data: dict[str, np.ndarray]
    status: str
    t_fail: float
    wall_time: float
    meta: dict[str, Any] = field(default_factory=dict)
    n_events: int | None = None  # switching instants located (rk4_events), else None

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[name]

    @property
    def t(self) -> np.ndarray:
        return self.data["t"]

    def to_pandas(self):
        """The log as a pandas DataFrame (pandas imported lazily)."""
        import pandas as pd

        return pd.DataFrame(self.data)


def simulate(params: SimParams | dict[str, Any] | None = None) -> SimResult:
    """Run one closed-loop simulation of Figure 1.

    ``params`` is a SimParams, or a dict of (dotted) overrides of the Table 1 defaults.
    """
    p = params if isinstance(params, SimParams) else make_params(params)
    kp = pack(p)
    log = np.empty((log_rows(kp), NLOG))
    start = time.perf_counter()
    n_events = None
    if kp.solver_method == METHOD["rk4_events"]:
        from fcomp.events import simulate_events_kernel  # compiled on first use only

        rows, status, t_fail, n_events = simulate_events_kernel(kp, initial_state(p), log)
        n_events = int(n_events)
    else:
        rows, status, t_fail = kernel.simulate_kernel(kp, initial_state(p), log)
    wall = time.perf_counter() - start
    data = {name: log[:rows, j].copy() for j, name in enumerate(LOG_COLUMNS)}
    return SimResult(p, data, STATUS_NAMES[int(status)], float(t_fail), wall, n_events=n_events)
