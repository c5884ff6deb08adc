"""The layout of a table: which parameters make its rows and which its columns
(:class:`TableLayout`, the ``[table]`` section of a config), and the cell each run falls
in. fcomp.experiment.config checks a config's runs against it; fcomp.experiment.table builds the tables.
"""

from __future__ import annotations

import math
from typing import Any, Iterable

from pydantic import BaseModel, ConfigDict

from fcomp.errors import ParameterError

#: The name of the sweep axis that picks a case preset ([cases.NAME] of a config).
CASE = "case"
#: The label numbering a run's draw in a block with sampled axes (fcomp.experiment.sampling); runs
#: that differ only in it share a table cell.
SAMPLE = "sample"

#: The paper prints no observer gain for its two rows without an observer.
NO_OBSERVER_CASES = ("no_friction", "no_compensation")


class TableLayout(BaseModel):
    """How runs become the rows and columns of a paper-style table."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    rows: tuple[str, ...] = (CASE, "observer.k")
    columns: str = "measurement.delay"
    metrics: tuple[str, ...] = ("rise_time", "settling_time", "steady_state")


def norm_key(value: Any) -> Any:
    """Missing values (None, NaN) compare equal to each other in row keys."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return None
    return value


def cell_key(case: Any, flat: dict[str, Any], layout: TableLayout) -> tuple:
    """The table row (values of layout.rows) and column value of a run, from its case label
    and its flattened parameters."""
    row = tuple(case if n == CASE else norm_key(flat.get(n)) for n in layout.rows)
    return row, flat.get(layout.columns)


def check_cells(runs: Iterable[tuple[dict, dict]], layout: TableLayout, where: str) -> None:
    """Refuse two runs (labels, flattened parameters) that fall in the same table cell."""
    cells: dict[tuple, dict] = {}
    for labels, flat in runs:
        key = cell_key(labels.get(CASE), flat, layout) + (labels.get(SAMPLE),)
        if key in cells:
            a = ", ".join(f"{k}={v}" for k, v in cells[key].items())
            b = ", ".join(f"{k}={v}" for k, v in labels.items())
            raise ParameterError(
                f"{where}: table: runs [{a}] and [{b}] fall in the same cell; "
                "add the axis that tells them apart to table.rows"
            )
        cells[key] = labels
