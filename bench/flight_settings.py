"""How each flight setting in firmware_params/paper.yaml changes the paper's step mission in the SITL.

Flies missions/paper_step.yaml in host and onboard mode with the shipped parameter file and with
each flight setting put back to the paper's printed law, and prints the largest position error
at the end of the five steps, the largest tilt and the outcome. README quotes its output.

    python bench/flight_settings.py [--json]
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from cfctl.flightlog import read_flight_log
from cfctl.mission import load_mission

MISSION = "missions/paper_step.yaml"
PARAMS = Path("firmware_params/paper.yaml")
VARIANTS = {
    "shipped": [],
    "sgn(e_p) in (25)": [("boundary_layer_m: 0.05", "boundary_layer_m: 0.0")],
    "sgn(e_Θ) in (43)": [("boundary_layer_rad: 0.05", "boundary_layer_rad: 0.0")],
    "Θ_d filter 100 rad/s": [("omega_radps: 30.0", "omega_radps: 100.0")],
    "tilt limit 20°": [("max_tilt_deg: 15.0", "max_tilt_deg: 20.0")],
    "tilt limit 30°": [("max_tilt_deg: 15.0", "max_tilt_deg: 30.0")],
}
VARIANTS["all as printed"] = [s for k in ("sgn(e_p) in (25)", "sgn(e_Θ) in (43)", "Θ_d filter 100 rad/s",
                                         "tilt limit 30°") for s in VARIANTS[k]]


def step_end_errors(log, mission) -> list[float]:
    """‖p − p_d‖ just before every reference change and at the end of the mission [m]."""
    m = log.phase_mask("mission")
    t = log["t_s"][m] - log["t_s"][m][0]
    times = [p.t1 for p in mission.pieces]
    ref = np.column_stack([log[c][m] for c in ("x_ref_m", "y_ref_m", "z_ref_m")])
    jumps = np.nonzero(np.any(np.abs(np.diff(ref, axis=0)) > 1e-9, axis=1))[0]
    ends = sorted({float(t[j]) for j in jumps} | set(times))
    err = np.linalg.norm(np.column_stack([log[c][m] for c in ("x_m", "y_m", "z_m")]) - ref, axis=1)
    return [float(err[max(np.searchsorted(t, te) - 1, 0)]) for te in ends]


def main() -> int:
    mission = load_mission(MISSION)
    base = PARAMS.read_text()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, subs in VARIANTS.items():
            text = base
            for a, b in subs:
                if a not in text:
                    raise SystemExit(f"{PARAMS} no longer contains '{a}'")
                text = text.replace(a, b)
            params = Path(tmp) / "p.yaml"
            params.write_text(text)
            for mode in ("host", "onboard"):
                log_path = Path(tmp) / f"{mode}.csv"
                subprocess.run([sys.executable, "-m", "cfctl", "fly", MISSION, "--no-live", "--mode", mode,
                                "--params", str(params), "--log", str(log_path)], capture_output=True)
                log = read_flight_log(log_path)
                done = log.meta["outcome"] == "completed"
                errs = step_end_errors(log, mission) if done else []
                rows.append({"setting": name, "mode": mode, "outcome": log.meta["outcome"],
                             "max_step_end_error_mm": round(max(errs) * 1000, 1) if errs else None,
                             "max_tilt_deg": round(log.meta.get("max_tilt_deg", float("nan")), 1),
                             "reason": log.meta.get("reason", "")})
    if "--json" in sys.argv:
        print(json.dumps(rows))
        return 0
    print(f"{'setting':24s} {'mode':8s} {'outcome':10s} {'step-end err':>13s} {'max tilt':>9s}")
    for r in rows:
        err = f"{r['max_step_end_error_mm']:.1f} mm" if r["max_step_end_error_mm"] is not None else "—"
        print(f"{r['setting']:24s} {r['mode']:8s} {r['outcome']:10s} {err:>13s} {r['max_tilt_deg']:8.1f}°"
              + (f"  ({r['reason']})" if r["outcome"] != "completed" else ""))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
