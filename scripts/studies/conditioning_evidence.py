"""Evidence for the conditioning check (issue 19): which runs have no single value, why, and
what an independent integration of the same runs says.

For each paper table this sweeps every run with plain RK4 (no event location, no stuck
mode: the sign functions integrated straight through) at two small steps (Table 2: 1e-5
and 5e-6 s; Table 3, LuGre: 2.5e-5 and 1.25e-5 s) and keeps their metrics under
results/studies/conditioning/<table>-rk4-<h>.parquet. :func:`render` joins them with the
committed results/<table>/metrics.parquet (rk4_events, swept with --check-conditioning)
and prints, per table, the counts and one line per run without a single value: its range,
the perturbations that move it (conditioning_cause) and RK4's values. A test compares the
output with docs/conditioning.md.

    python scripts/studies/conditioning_evidence.py            # sweep what is missing, print
    python scripts/studies/conditioning_evidence.py --render   # print from the kept files
"""
from __future__ import annotations

import math
import shutil
import sys
import tempfile
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "results" / "studies" / "conditioning"
#: table -> the two steps of plain RK4 [s].
RK4_STEPS = {"table2": (1e-5, 5e-6), "table3": (2.5e-5, 1.25e-5)}
KEY = ["case", "observer.k", "measurement.delay"]
METRICS = ("rise_time", "settling_time", "steady_state")
TOL = {"rise_time": 0.01, "settling_time": 0.01, "steady_state": 0.001}


def _path(table: str, h: float) -> Path:
    return OUT / f"{table}-rk4-{h:g}.parquet"


def run(table: str, h: float) -> None:
    """Sweep ``table`` with plain RK4 at step ``h`` and keep its metrics."""
    sys.path.insert(0, str(Path(__file__).parent))
    from candidates import variant

    from fcomp.sweep.runner import sweep

    with tempfile.TemporaryDirectory() as tmp:
        s = sweep(variant(table, {"solver.method": "rk4", "solver.step": h}), Path(tmp),
                  jobs=2)
        OUT.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(s.out / "metrics.parquet", _path(table, h))
        print(f"{table} rk4 h={h:g}: {s.total} runs in {s.wall_time:.0f} s", file=sys.stderr,
              flush=True)


def _agree(a: pd.Series, b: pd.Series) -> bool:
    """Both runs ended ok and every metric is equal within the check's tolerance (missing
    in both counts as equal)."""
    if a["status"] != "ok" or b["status"] != "ok":
        return False
    for m in METRICS:
        x, y = float(a[m]), float(b[m])
        if math.isnan(x) and math.isnan(y):
            continue
        if math.isnan(x) or math.isnan(y) or abs(x - y) > TOL[m]:
            return False
    return True


def joined(table: str) -> pd.DataFrame:
    """The committed runs of ``table`` with their check and RK4's metrics at both steps,
    and whether RK4 converged (its two steps agree) and agrees with rk4_events."""
    from fcomp.sweep import store

    ours, _ = store.read_table(ROOT / "results" / table / "metrics.parquet")
    ours = ours[ours["status"] == "ok"]
    h1, h2 = RK4_STEPS[table]
    a, _ = store.read_table(_path(table, h1))
    b, _ = store.read_table(_path(table, h2))
    cols = KEY + ["status", *METRICS]
    df = (ours.merge(a[cols], on=KEY, suffixes=("", "_rk4a"), how="left")
              .merge(b[cols], on=KEY, suffixes=("", "_rk4b"), how="left"))
    df[["status_rk4a", "status_rk4b"]] = df[["status_rk4a", "status_rk4b"]].fillna("missing")
    both = ["status", *METRICS]
    rk4a = df[[f"{m}_rk4a" for m in both]].set_axis(both, axis=1)
    rk4b = df[[f"{m}_rk4b" for m in both]].set_axis(both, axis=1)
    mine = df[both]
    df["rk4_converged"] = [_agree(rk4a.iloc[i], rk4b.iloc[i]) for i in range(len(df))]
    df["rk4_agrees"] = [bool(df["rk4_converged"].iloc[i]) and _agree(mine.iloc[i], rk4b.iloc[i])
                        for i in range(len(df))]
    return df


def causes(text: str) -> str:
    """conditioning_cause in short: the noise levels that move the run (of how many seeds),
    the offsets, the half step, the stiction reading."""
    parts = [c.strip() for c in (text or "").split(";") if c.strip()]
    noise: dict[str, int] = {}
    rest = []
    for c in parts:
        if c.startswith("v_o noise "):
            level = c.removeprefix("v_o noise ").split(" m/s")[0]
            noise[level] = noise.get(level, 0) + 1
        else:
            rest.append(c.removeprefix("v_o ").replace(" m/s", ""))
    out = []
    if noise:
        out.append("noise " + ", ".join(f"{lvl} ({n}/2)" for lvl, n in noise.items()))
    return "; ".join(out + rest)


def _v(x: float, fmt: str = ".3f") -> str:
    return "-" if math.isnan(x) else format(x, fmt)


def _label(r) -> str:
    k = "" if math.isnan(float(r["observer.k"])) else f", k = {r['observer.k']:g}"
    return f"{r['case']}{k}, T_d = {r['measurement.delay']:g}"


def render() -> str:
    """The tables of docs/conditioning.md, from the kept files."""
    lines = []
    for table in RK4_STEPS:
        df = joined(table)
        h1, h2 = RK4_STEPS[table]
        ill = df[df["conditioned"] == False]  # noqa: E712
        agree_marked = ill[ill["rk4_agrees"]]
        missed = df[(df["conditioned"] == True) & ~df["rk4_agrees"]]  # noqa: E712
        lines += [
            f"### {table.replace('table', 'Table ')}",
            "",
            f"- runs: {len(df)}; conditioned: {int((df['conditioned'] == True).sum())}; "  # noqa: E712
            f"without a single value: {len(ill)}",
            f"- plain RK4 converged (h = {h1:g} and {h2:g} s agree to 0.01 s / 0.001): "
            f"{int(df['rk4_converged'].sum())}; of those, agreeing with rk4_events: "
            f"{int(df['rk4_agrees'].sum())}",
            f"- marked although RK4 converged and agrees with rk4_events: {len(agree_marked)}; "
            f"conditioned although RK4 does not converge or disagrees: {len(missed)}",
            "",
            "| run | settling time, ours (range) | steady state (range) | RK4 settling "
            f"h = {h1:g} / {h2:g} s | RK4 | moved by (v_o noise in m/s, of 2 seeds) |",
            "|---|---|---|---|---|---|",
        ]
        for _, r in ill.iterrows():
            settle = (f"{_v(r['settling_time'])} ({_v(r['settling_time_low'])}-"
                      f"{_v(r['settling_time_high'])})")
            steady = (f"{_v(r['steady_state'], '.4f')} ({_v(r['steady_state_low'], '.4f')}-"
                      f"{_v(r['steady_state_high'], '.4f')})")
            rk4 = f"{_v(r['settling_time_rk4a'])} / {_v(r['settling_time_rk4b'])}"
            agrees = "agrees" if r["rk4_agrees"] else "converged, differs" \
                if r["rk4_converged"] else "not converged"
            lines.append(f"| {_label(r)} | {settle} | {steady} | {rk4} | {agrees} "
                         f"| {causes(r['conditioning_cause'])} |")
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"


def main(args: list[str]) -> None:
    if "--render" not in args:
        for table, steps in RK4_STEPS.items():
            for h in steps:
                if not _path(table, h).exists():
                    run(table, h)
    print(render(), end="")


if __name__ == "__main__":
    main(sys.argv[1:])
