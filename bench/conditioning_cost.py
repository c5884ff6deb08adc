"""The cost of the conditioning check (issue 19): a paper table's sweep with and without
``--check-conditioning``, on 2 loky workers.

    python bench/conditioning_cost.py [--repeat 3]

Each repetition sweeps Table 2 and Table 3 into fresh directories (nothing reused), first
as committed and then with the check (the runs and their perturbed runs, 9 or 10 per run),
the repetitions interleaved so that both see the same machine load. The workers are
started, and both kernels loaded, before the timed sweeps. Writes medians, the ratio of the
medians and the run counts to bench/results/conditioning_cost.json.
"""

from __future__ import annotations

import argparse
import datetime
import json
import platform
import statistics
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "bench" / "results" / "conditioning_cost.json"
TABLES = ("table2", "table3")


def main(repeat: int) -> None:
    from fcomp.experiment import config
    from fcomp.sweep.runner import sweep

    exps = {t: config.load(ROOT / "configs" / f"{t}.toml") for t in TABLES}
    with tempfile.TemporaryDirectory() as tmp:  # workers up, kernels loaded
        sweep(exps["table2"], tmp, jobs=2, only={"case": ["no_friction"]})
    times: dict[str, dict[str, list[float]]] = {t: {"plain": [], "checked": []} for t in TABLES}
    runs: dict[str, dict[str, int]] = {}
    for _ in range(repeat):
        for t in TABLES:
            for kind in ("plain", "checked"):
                with tempfile.TemporaryDirectory() as tmp:
                    s = sweep(exps[t], tmp, jobs=2, check_conditioning=kind == "checked")
                    times[t][kind].append(s.wall_time)
                    runs.setdefault(t, {})[kind] = s.total
                    print(f"{t} {kind}: {s.total} runs in {s.wall_time:.1f} s", flush=True)
    result = {"date": datetime.date.today().isoformat(), "host": platform.node(),
              "repeat": repeat, "workers": 2, "tables": {}}
    for t in TABLES:
        plain, checked = (statistics.median(times[t][k]) for k in ("plain", "checked"))
        result["tables"][t] = {"runs": runs[t]["plain"], "runs_checked": runs[t]["checked"],
                               "plain_s": round(plain, 2), "checked_s": round(checked, 2),
                               "ratio": round(checked / plain, 1), "all_s": times[t]}
    OUT.write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result["tables"], indent=1))


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    main(ap.parse_args().repeat)
