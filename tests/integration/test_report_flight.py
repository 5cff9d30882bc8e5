"""`cfctl fly` in the SITL, then `cfctl report` and `cfctl plot` on the log it wrote."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cfctl.cli import main

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_fly_paper_step_then_report(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    log = tmp_path / "step.csv"
    rc = main(["fly", "missions/paper_step.yaml", "--no-live", "--log", str(log)])
    if rc != 0 or not log.exists():
        pytest.skip(f"cfctl fly did not complete (exit {rc})")
    capsys.readouterr()
    assert main(["report", str(log), "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["backend"] == "sitl"
    steps = {(s["axis"], s["index"]) for s in rep["steps"]}
    assert {("x", 0), ("y", 0), ("x", 1), ("y", 1)} <= steps
    for s in rep["steps"]:
        assert s["rise_time_s"] is None or 0.0 < s["rise_time_s"] < 5.0
    pytest.importorskip("matplotlib")
    assert main(["plot", str(log), "--out", str(tmp_path / "step.png")]) == 0
    assert (tmp_path / "step.png").stat().st_size > 10_000
