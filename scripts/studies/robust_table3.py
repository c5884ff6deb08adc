"""Robustness of Table 3's compensators at T_d = 0.2 s to the plant's friction and delay
(configs/studies/robust_table3.toml; docs/studies.md, section 5).

Runs the sampled sweep (200 draws of Fc, Fs, sigma0 and the true delay per row; the model
keeps the nominal delay and bound) and the same config at the nominal plant (the sampled
axes removed), then prints, per row, the nominal metrics beside the median and 5 %/95 %
quantiles over the draws (fcomp.experiment.robust), the fractions that diverged or did not settle,
and the Spearman rank correlation of the settling time (unsettled = inf) with each drawn
parameter and with the delay error T_d - T_model.

    python scripts/studies/robust_table3.py [--out results/studies] [--jobs 2] [--report]

Writes OUT/robust_table3/ and OUT/robust_table3_nominal/ (metrics.parquet, table.parquet;
no response files: 2,600 of them would take some 3 GB).
"""

from __future__ import annotations

import argparse
import tomllib
from pathlib import Path

import numpy as np
from scipy import stats

from fcomp.experiment import config
from fcomp.sweep import store
from fcomp.experiment.robust import summary
from fcomp.report.robust_text import render
from fcomp.sweep.runner import sweep
from fcomp.experiment.sampling import BLOCK_KEYS, is_sampled
from fcomp.experiment.layout import CASE, TableLayout, cell_key
from fcomp.experiment.table import row_label

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "configs" / "studies" / "robust_table3.toml"


def nominal():
    """The study's config at the nominal plant: the sampled axes and their settings gone."""
    text = CONFIG.read_text()
    raw = tomllib.loads(text)
    raw["name"] += "_nominal"
    raw["sweep"] = [{k: v for k, v in block.items() if k not in BLOCK_KEYS and not is_sampled(v)}
                    for block in raw["sweep"]]
    return config.from_dict(raw, source=text + "\n# nominal: sampled axes removed\n",
                            where=str(CONFIG.relative_to(ROOT)))


def _fmt(v: float) -> str:
    return "—" if np.isnan(v) else ("inf" if np.isinf(v) else f"{v:.2f}")


def report(out: Path) -> None:
    df, meta = store.read_table(out / "robust_table3" / "metrics.parquet")
    nom, _ = store.read_table(out / "robust_table3_nominal" / "metrics.parquet")
    layout = TableLayout(**meta["layout"])
    table = summary(df, layout)
    print(render(table, layout, "markdown", "robust_table3: median [5 %, 95 %] over 200 draws"))
    print("| Row | nominal rise / settling / steady | settling median [5 %, 95 %] | "
          "not settled | rho(Fc) | rho(Fs) | rho(sigma0) | rho(T_d - T_model) |")
    print("|---|---|---|---|---|---|---|---|")
    key = [row_label(cell_key(r.get(CASE), r, layout)[0], layout) for _, r in df.iterrows()]
    df = df.assign(row=key, delay_error=df["measurement.delay"] - df["controller.assumed_delay"])
    nom = nom.assign(row=[row_label(cell_key(r.get(CASE), r, layout)[0], layout)
                          for _, r in nom.iterrows()]).set_index("row")
    for _, rec in table.iterrows():
        part = df[df["row"] == rec["row"]]
        n = nom.loc[rec["row"]]
        ts = part["settling_time"].fillna(np.inf).to_numpy()
        rho = [stats.spearmanr(part[c], ts).statistic
               for c in ("friction.Fc", "friction.Fs", "friction.sigma0", "delay_error")]
        print(f"| {rec['row']} | {_fmt(n['rise_time'])} / {_fmt(n['settling_time'])} / "
              f"{_fmt(n['steady_state'])} | {_fmt(rec['settling_time:median'])} "
              f"[{_fmt(rec['settling_time:q05'])}, {_fmt(rec['settling_time:q95'])}] | "
              f"{rec['unsettled']:.0%} | " + " | ".join(f"{r:+.2f}" for r in rho) + " |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "studies")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--report", action="store_true", help="only print the stored results")
    args = parser.parse_args()
    if not args.report:
        for exp in (config.load(CONFIG), nominal()):
            s = sweep(exp, args.out, jobs=args.jobs, responses=False)
            print(f"<!-- {exp.name}: {s.total} runs, {s.ran} ran, {len(s.failed)} failed, "
                  f"{s.wall_time:.0f} s -->", flush=True)
    report(args.out)


if __name__ == "__main__":
    main()
