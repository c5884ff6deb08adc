"""The paper's published Tables 2 and 3, shipped as package data (fcomp/data/table*.csv).

Long form, one metric value per row: table, case, k, delay, metric, value, N, marker.
"""

from __future__ import annotations

from functools import lru_cache
from importlib import resources
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pandas loads when a table is read: a worker needs only the constants
    import pandas as pd

#: The row labels the paper prints, by case name.
CASE_LABELS = {
    "no_friction": "No friction exists",
    "no_compensation": "No friction cancellation",
    "exact": "Cancellation with exactly known v(t)",
    "none": "Cancellation without prediction",
    "euler": "Euler approximation",
    "pade1": "1st order Pade inverse",
    "heun": "Heun's method",
    "pade2": "2nd order Pade inverse",
    "compensation": "Friction cancellation",
}

#: The velocity predictors as the paper names them in its figures and tables.
PREDICTOR_LABELS = {
    "exact": "exactly known v(t)",
    "none": "without prediction",
    "euler": "Euler approximation",
    "pade1": "1st order Pade inverse",
    "heun": "Heun's method",
    "pade2": "2nd order Pade inverse",
}

#: Tolerances of the reproduction check: seconds on times, absolute on values.
TOLERANCE = {"rise_time": 0.05, "settling_time": 0.05, "steady_state": 0.01}


@lru_cache(maxsize=None)
def published(table: int) -> pd.DataFrame:
    """The published values of Table 2 or 3 (k is NaN for the rows without an observer)."""
    import pandas as pd

    with resources.files("fcomp.data").joinpath(f"table{table}.csv").open() as fh:
        df = pd.read_csv(fh)
    df["N"] = df["N"].fillna(100.0)
    return df
