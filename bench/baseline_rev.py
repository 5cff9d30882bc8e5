"""Run a bench's flights from another revision of the project, interleaved with this one.

A speed-up is measured as a ratio in one run on the same machine and load: `checkout` extracts
``git archive REV`` into a temporary directory, `run_in_tree` runs a snippet of Python against a
source tree (``PYTHONPATH`` = that tree and its ``bench/``) in a fresh interpreter and returns
the JSON object it prints last. The bench scripts alternate the two trees per repeat.
"""

from __future__ import annotations

import contextlib
import json
import os
import platform
import statistics
import subprocess
import sys
import tarfile
import tempfile
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


@contextlib.contextmanager
def checkout(rev: str) -> Iterator[Path]:
    """The project's files at ``rev`` (any git revision) in a temporary directory."""
    with tempfile.TemporaryDirectory(prefix="bench-baseline-") as tmp:
        archive = Path(tmp) / "src.tar"
        subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", "-o", str(archive), rev],
                       check=True)
        tree = Path(tmp) / "tree"
        with tarfile.open(archive) as tar:
            tar.extractall(tree, filter="data")
        yield tree


def run_in_tree(tree: Path, code: str) -> dict:
    """Run ``code`` with ``tree`` first on the import path; the last stdout line, parsed as JSON."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join((str(tree), str(tree / "bench"))))
    out = subprocess.run([sys.executable, "-c", code], cwd=tree, env=env, check=True,
                         capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def interleaved(rev: str, code: str, repeat: int) -> tuple[list[dict], list[dict]]:
    """Each repeat's figures from ``code`` for ``rev`` and for this tree, the two alternating
    (which runs first alternates too)."""
    runs: tuple[list[dict], list[dict]] = ([], [])
    with checkout(rev) as base:
        for i in range(max(1, repeat)):
            pair = [(base, runs[0]), (ROOT, runs[1])]
            for tree, r in pair if i % 2 == 0 else pair[::-1]:  # ABBA: no tree always second
                r.append(run_in_tree(tree, code))
    return runs


def summary(base: list[dict], this: list[dict]) -> dict:
    """Per figure: best of each tree, the ratio of the bests, and the median ratio of the pairs
    run back to back (the steadier figure on a machine whose load changes between runs)."""
    out = {}
    for k in base[0]:
        b, t = [r[k] for r in base], [r[k] for r in this]
        out[k] = {"baseline": min(b), "this": min(t), "ratio_of_best": min(t) / min(b),
                  "median_pair_ratio": statistics.median(y / x for x, y in zip(b, t, strict=True))}
    return out


def print_comparison(bench: str, rev: str, repeat: int, rows: dict, labels: tuple[tuple[str, str], ...],
                     title: str, realtime: bool = False) -> None:
    """`summary` rows as one JSON line on stdout and a table on stderr (``labels``: key, text);
    ``realtime``: the figures are µs per simulated ms, so × real time is printed too."""
    print(json.dumps({"bench": bench, "baseline_rev": rev, "repeat": repeat, "clock": "process_time",
                      "us_per_sim_ms": rows, "python": platform.python_version(),
                      "machine": platform.machine()}))
    print(f"{title:34s} {rev[:12]:>10s} {'this tree':>10s} {'ratio':>7s} {'median pair ratio':>18s}",
          file=sys.stderr)
    for k, label in labels:
        r = rows[k]
        rate = (f"   (× real time {1e3 / r['baseline']:.1f} → {1e3 / r['this']:.1f})" if realtime else "")
        print(f"{label:34s} {r['baseline']:10.2f} {r['this']:10.2f} {r['ratio_of_best']:7.2f} "
              f"{r['median_pair_ratio']:18.2f}{rate}", file=sys.stderr)
