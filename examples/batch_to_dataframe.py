"""A small batch of Simulation 1 runs, one per seed, as a table of runs x metrics.

Shows :func:`antislip.experiments.batch.run_batch`: the runs of
:func:`~antislip.experiments.batch.simulation1_runs` go through one compiled call, and
:meth:`~antislip.BatchResult.to_pandas` gives a ``pandas.DataFrame`` (one row per run). Without
pandas installed the same columns come from :meth:`~antislip.BatchResult.table`. It prints the
table, the success rate and summary statistics (count, mean, std, min, max) of the RMS columns.

Run it with::

    .venv/bin/python examples/batch_to_dataframe.py --runs 8 --steps 4000

(RMS errors are measured from step 3000 on, so ``--steps`` of 3000 or fewer leaves them NaN.)
"""

from __future__ import annotations

import argparse
import importlib.util
from pathlib import Path

import numpy as np

from antislip.experiments.batch import run_batch, simulation1_runs

RMS_COLUMNS = ("rms_v_error", "rms_omega_error", "rms_v_error_first_1000")
SHOWN = ("task", "status", "success", *RMS_COLUMNS, "weights_settled_step")


def describe(columns: dict[str, np.ndarray]) -> str:
    """count/mean/std/min/max of numeric columns (NaN ignored), like DataFrame.describe()."""

    def stats(col: np.ndarray) -> list[float]:
        a = col[np.isfinite(col)]
        if a.size == 0:
            return [0, np.nan, np.nan, np.nan, np.nan]
        std = float(np.std(a, ddof=1)) if a.size > 1 else np.nan
        return [a.size, float(np.mean(a)), std, float(np.min(a)), float(np.max(a))]

    rows = {name: stats(col) for name, col in columns.items()}
    lines = [" " * 6 + "".join(f"{name:>24}" for name in columns)]
    for k, stat in enumerate(("count", "mean", "std", "min", "max")):
        lines.append(f"{stat:<6}" + "".join(f"{rows[n][k]:>24.6g}" for n in columns))
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    parser.add_argument("--runs", type=int, default=8, help="number of seeds (0, 1, ...)")
    parser.add_argument("--steps", type=int, default=4000, help="steps of each run")
    parser.add_argument(
        "--out", type=Path, default=None, help="if given, write the table there as batch.csv"
    )
    args = parser.parse_args(argv)

    batch = run_batch(simulation1_runs(range(args.runs), steps=args.steps))
    table = batch.table()

    if importlib.util.find_spec("pandas") is not None:
        df = batch.to_pandas()
        print("table (pandas.DataFrame):")
        print(df[list(SHOWN)].to_string())
        summary = df[list(RMS_COLUMNS)].describe().to_string()
        if args.out is not None:
            args.out.mkdir(parents=True, exist_ok=True)
            df.to_csv(args.out / "batch.csv")
    else:
        print("table (pandas not installed; BatchResult.table() columns):")
        print("run " + " ".join(f"{name:>22}" for name in SHOWN))
        for i in range(len(batch)):
            print(f"{i:<3} " + " ".join(f"{_cell(table[name][i]):>22}" for name in SHOWN))
        summary = describe({name: table[name].astype(float) for name in RMS_COLUMNS})
        if args.out is not None:
            args.out.mkdir(parents=True, exist_ok=True)
            header = ",".join(["run", *table])
            rows = [
                ",".join([str(i), *(_cell(col[i]) for col in table.values())])
                for i in range(len(batch))
            ]
            (args.out / "batch.csv").write_text("\n".join([header, *rows]) + "\n")

    success = np.asarray(batch.success)
    print(f"success rate: {success.mean():.0%} ({int(success.sum())} of {success.size} runs)")
    print("RMS columns describe():")
    print(summary)
    return 0


def _cell(value: object) -> str:
    if isinstance(value, float | np.floating):
        return f"{value:.6g}"
    return str(value)


if __name__ == "__main__":
    raise SystemExit(main())
