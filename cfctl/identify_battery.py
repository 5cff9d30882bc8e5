"""The battery part of ``cfctl identify``: a log's voltage and the current its motors drew, fitted
with the simulator's own battery model (`cfcore.battery`, `cfcore.battery_fit`).

Per log, on the power-management grid (10 ms): ``vbat_v`` interpolated, the total thrust held from
the last row — the static thrust identify already reads from ``m*_pwm``/``m*_cmd`` (0 with the
motors off; the current follows the PWM at once, not the rotors' lag, as the simulator's does:
docs/model.md §1.8), or, where no motor command is logged, the thrust the path needed at a mass the user
states (``--mass``; the current is then known only up to that mass). The pack's charge at the start
is the one its rest voltage reads (the rows before motor start: at least `MIN_REST_S` of them).
R0, R1, τ1 and the charge-axis warp γ are fitted (the capacity only when asked: it runs along a
ridge with γ), with 95 % intervals (bootstrap over flights from `BOOT_MIN_FLIGHTS` flights, else the
Gauss–Newton covariance over 5 s blocks) and a k-fold holdout over flights.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from cfcore.battery import PM_PERIOD_S, BatteryParams
from cfcore.battery_fit import (
    VoltageTrace,
    bootstrap_ci95,
    fit_battery,
    gauss_newton_ci95,
    holdout_rmse,
    motor_start_index,
    thrust_demand,
)
from cfcore.errors import InputError

BATTERY_KEYS = ("r_int", "r1", "tau1", "soc_exponent", "capacity_mah")
"""Battery parameters identify can fit (vehicle-file / ``sitl://`` option names)."""
DEFAULT_BATTERY = ("r_int", "r1", "tau1", "soc_exponent")
MIN_REST_S = 0.3
"""Rest before motor start a log needs: its mean voltage sets the charge the pack starts with [s]."""
PLAUSIBLE = {"r_int": (0.01, 1.0), "r1": (1e-4, 1.0), "tau1": (0.1, 300.0), "soc_exponent": (0.3, 4.0),
             "capacity_mah": (20.0, 2000.0)}
"""Where a fitted value means something for a 1-cell pack of a Crazyflie (R in Ω, τ1 in s, mAh);
a fit that runs outside (τ1 of 10¹³ s on 25 s flights) has met a parameter the logs do not
determine, which is then held at the simulator's value and the rest refitted."""
BOOT_MIN_FLIGHTS = 4
BOOTSTRAP = 20


def _grid(t: np.ndarray) -> np.ndarray:
    return np.arange(t[0], t[-1], PM_PERIOD_S)


def _held(t: np.ndarray, x: np.ndarray, grid: np.ndarray) -> np.ndarray:
    return x[np.clip(np.searchsorted(t, grid, side="right") - 1, 0, len(t) - 1)]


def battery_trace(path: str, t: np.ndarray, vbat: np.ndarray, motor_thrust_n: np.ndarray | None,
                  pos: np.ndarray | None, mass_kg: float | None, asked: Sequence[str]) -> VoltageTrace:
    """One log on the 10 ms grid. ``motor_thrust_n``: total static thrust per row of the logged
    motor signals (None when none is logged); ``pos`` (n, 3) the path, for the thrust it needed at
    ``mass_kg``. `InputError` naming the parameters for a log that cannot serve the fit."""
    what = ", ".join(asked)
    ok = np.isfinite(vbat) & np.isfinite(t)
    if ok.sum() < 100:
        raise InputError(path, "vbat_v", f"{what} cannot be fitted: fewer than 100 battery voltage rows")
    t, vbat = t[ok], vbat[ok]
    grid = _grid(t)
    v = np.interp(grid, t, vbat)
    if motor_thrust_n is not None:
        thrust = _held(t, np.nan_to_num(motor_thrust_n[ok]), grid)
        on = np.flatnonzero(thrust > 0.0)
        i0 = int(on[0]) if len(on) else None
    else:
        if mass_kg is None:
            raise InputError(path, "m1_cmd", f"{what} cannot be fitted: the log has no motor commands "
                             "(m1_cmd…m4_cmd, m1_pwm…m4_pwm) to read the current from; give --mass KG to "
                             "read it from the thrust the path needed at that mass")
        if pos is None:
            raise InputError(path, "z_m", f"{what} cannot be fitted: no motor commands and no path (x_m, y_m, z_m)")
        i0 = motor_start_index(v)
        p = np.column_stack([np.interp(grid, t, np.nan_to_num(pos[ok, j])) for j in range(3)])
        thrust = thrust_demand(p, i0 or 0, mass_kg) if i0 is not None else np.zeros_like(v)
    if i0 is None:
        raise InputError(path, "vbat_v", f"{what} cannot be fitted: no motor start in the log")
    if grid[i0] - grid[0] < MIN_REST_S:
        raise InputError(path, "vbat_v", f"{what} cannot be fitted: the log starts {grid[i0] - grid[0]:.2f} s "
                         f"before motor start; the rest voltage needs ≥ {MIN_REST_S:g} s of it")
    return VoltageTrace(path, grid, v, thrust, float(grid[i0]), float(np.mean(v[:i0])))


def open_sides(name: str, ci: Sequence[float]) -> list[str]:
    """The sides ("below", "above") on which an interval of battery parameter ``name`` reaches the
    end of `PLAUSIBLE`, where the logs leave it open (none for a parameter without a range)."""
    if name not in PLAUSIBLE:
        return []
    lo, hi = PLAUSIBLE[name]
    return [side for side, past in (("below", ci[0] <= lo), ("above", ci[1] >= hi)) if past]


def _fitted_entry(name: str, value: float, ci: tuple[float, float], source: str) -> dict[str, object]:
    """A fitted parameter's entry. An interval that runs past `PLAUSIBLE` on a side says the logs
    leave the parameter open there (on one 26 s CrazyPAD log R1, τ1 and γ all are): it is cut at the
    range's end and the source says so, rather than reaching 10³⁰⁰ Ω."""
    lo, hi = PLAUSIBLE[name]
    sides = open_sides(name, ci)
    if sides:
        source += (f"; the interval runs past the plausible {lo:g}–{hi:g} {' and '.join(sides)}: these logs "
                   "leave it open there, and it is cut at the range's end")
    return {"value": float(f"{value:.4g}"),
            "ci95": [float(f"{max(ci[0], lo):.4g}"), float(f"{min(ci[1], hi):.4g}")], "source": source}


def fit_battery_parameters(traces: Sequence[VoltageTrace], names: Sequence[str], folds: int,
                           base: BatteryParams = BatteryParams(), seed: int = 1
                           ) -> tuple[dict[str, dict[str, object]], dict[str, object]]:
    """({name: {value, ci95, source}}, holdout) for ``names``, the others held at ``base``; a name
    whose fit leaves `PLAUSIBLE` is held at ``base`` too and reported as not determined."""
    names = list(names)
    held: dict[str, float] = {}
    while True:
        f = fit_battery(traces, base, names)
        off = {n: getattr(f.params, n) for n in names
               if not PLAUSIBLE[n][0] <= getattr(f.params, n) <= PLAUSIBLE[n][1]}
        if not off or len(off) == len(names):
            break
        held.update(off)
        names = [n for n in names if n not in off]
    if len(traces) >= BOOT_MIN_FLIGHTS:
        ci = bootstrap_ci95(traces, f, BOOTSTRAP, seed)
        how = f"bootstrap over the {len(traces)} flights ({BOOTSTRAP} refits)"
    else:
        ci = gauss_newton_ci95(traces, f)
        how = "Gauss–Newton covariance over 5 s blocks (fewer than 4 flights to resample)"
    rms = f.rms_v(len(traces))
    src = (f"cfctl identify: the battery model (cfcore.battery) fitted to vbat_v of {len(traces)} flight(s) "
           f"from motor start, per-flight RMS {rms * 1000:.1f} mV at the fit; 95 % interval by {how}")
    params: dict[str, dict[str, object]] = {
        n: _fitted_entry(n, getattr(f.params, n), ci[n], src) for n in f.names}
    for n, ran in held.items():
        params[n] = {"value": None, "ci95": None,
                     "source": f"not determined: its fit ran to {ran:.3g}, outside {PLAUSIBLE[n]}; held at the "
                               f"simulator's {getattr(base, n):g} while the others were fitted"}
    return params, holdout_rmse(traces, base, f.names, folds)
