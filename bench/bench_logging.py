"""Flight-log writer overhead per row against a plain ``csv.writer`` in the same run.

Rows as the flight runner writes them: every core column plus the host FTSMC's diagnostics
(51 columns, floats), given as a dict. Variants:

* ``flightlog``      — `cfctl.flightlog.FlightLogWriter.write` (dict → formatted row, flush per row);
* ``csv_flush``      — ``csv.writer.writerow(list)`` + ``flush()`` per row (same durability);
* ``csv``            — ``csv.writer.writerow(list)`` alone (buffered, the plain baseline).

Prints one JSON object (stdout) and a table (stderr): µs per row and the ratio to ``csv``.
At 100 Hz a flight has a 10 000 µs budget per tick. Run: ``python bench/bench_logging.py``.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import platform
import sys
import tempfile
import time
from pathlib import Path

from cfctl.flightlog import CORE_COLUMNS, FlightLogWriter

DIAG = ("d1x_hat_mps2", "d1y_hat_mps2", "d1z_hat_mps2", "s1x", "s1y", "s1z",
        "delta1x_mps", "delta1y_mps", "delta1z_mps", "u1x_mps2", "u1y_mps2", "u1z_mps2",
        "sat_thrust", "sat_tilt", "clamp_u3", "fallback")


def make_rows(n: int) -> list[dict[str, object]]:
    cols = [c for c in CORE_COLUMNS if c != "phase"] + list(DIAG)
    rows = []
    for k in range(n):
        r: dict[str, object] = {c: math.sin(0.001 * k + i) * 0.37 for i, c in enumerate(cols)}
        r["t_s"] = k * 0.01
        r["phase"] = "mission"
        rows.append(r)
    return rows


def _time(fn, repeats: int) -> float:
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def bench(n_rows: int = 20_000, repeats: int = 3) -> dict:
    rows = make_rows(n_rows)
    columns = list(CORE_COLUMNS) + list(DIAG)
    lists = [[r.get(c, "") for c in columns] for r in rows]
    with tempfile.TemporaryDirectory() as d:
        base = Path(d)

        def flightlog() -> None:
            w = FlightLogWriter(base / "a.csv", extra_columns=DIAG, meta={"bench": True})
            for r in rows:
                w.write(r)
            w.close("completed")

        def csv_flush() -> None:
            with (base / "b.csv").open("w", newline="") as f:
                wr = csv.writer(f)
                wr.writerow(columns)
                for r in lists:
                    wr.writerow(r)
                    f.flush()

        def csv_plain() -> None:
            with (base / "c.csv").open("w", newline="") as f:
                wr = csv.writer(f)
                wr.writerow(columns)
                for r in lists:
                    wr.writerow(r)

        t = {"flightlog": _time(flightlog, repeats), "csv_flush": _time(csv_flush, repeats),
             "csv": _time(csv_plain, repeats)}
    per_row = {k: v / n_rows * 1e6 for k, v in t.items()}
    return {"benchmark": "bench_logging", "unit": "us per row", "rows": n_rows,
            "columns": len(columns), "python": platform.python_version(),
            "per_row_us": per_row,
            "ratio_to_csv": {k: v / per_row["csv"] for k, v in per_row.items()},
            "overhead_vs_csv_flush_us": per_row["flightlog"] - per_row["csv_flush"]}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=20_000)
    args = ap.parse_args(argv)
    res = bench(args.rows)
    print(json.dumps(res))
    from rich.console import Console
    from rich.table import Table

    t = Table(title=f"bench_logging: {res['rows']} rows × {res['columns']} columns")
    t.add_column("writer")
    t.add_column("µs / row", justify="right")
    t.add_column("× csv", justify="right")
    for k, v in res["per_row_us"].items():
        t.add_row(k, f"{v:.2f}", f"{res['ratio_to_csv'][k]:.2f}")
    Console(stderr=True).print(t)
    return 0


if __name__ == "__main__":
    sys.exit(main())
