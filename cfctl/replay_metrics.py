"""Battery-voltage agreement between a replayed (simulated) flight and the real one it replays.

Plain functions of sampled traces (numpy arrays, SI units, times in s from the start of the log),
shared by the battery fit (``bench/battery_fit.py``) and flight replays. ``t_motor_s`` is when the
motors started; the rest voltage is the mean before it. Signed errors are simulated − real.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

LOW_VOLTAGE_V = 3.2
"""Low-battery threshold [V]: the default of the firmware parameter ``pm.lowVoltage`` (FW
``pm_stm32f4.c``; the SITL's `sitl.firmware.pm.PowerManagement` uses the same figure)."""
SAG_WINDOW_S = (1.5, 2.5)
"""Window after motor start over which the loaded voltage is averaged for the take-off sag [s]."""
END_WINDOW_S = 1.0
"""Length of the final stretch whose mean is the end voltage [s]."""
MEAN_WINDOW_S = 1.0
"""Trailing mean the low-voltage crossing is judged on [s] (a single noisy sample is not a crossing)."""


def rest_voltage(t: np.ndarray, v: np.ndarray, t_motor_s: float) -> float:
    """Mean voltage before the motors start [V]."""
    return float(np.mean(v[t < t_motor_s]))


def sag(t: np.ndarray, v: np.ndarray, t_motor_s: float) -> float:
    """Rest voltage − mean over `SAG_WINDOW_S` after motor start [V] (positive: the voltage fell)."""
    lo, hi = SAG_WINDOW_S
    w = (t >= t_motor_s + lo) & (t <= t_motor_s + hi)
    return rest_voltage(t, v, t_motor_s) - float(np.mean(v[w]))


def end_voltage(t: np.ndarray, v: np.ndarray) -> float:
    """Mean over the last `END_WINDOW_S` of the log [V]."""
    return float(np.mean(v[t >= t[-1] - END_WINDOW_S]))


def trailing_means(t: np.ndarray, v: np.ndarray, t_motor_s: float) -> tuple[np.ndarray, np.ndarray]:
    """The trailing `MEAN_WINDOW_S` means of ``v`` from motor start on: (the time each window ends
    at, its mean); both empty for a flight shorter than one window."""
    dt = float(np.median(np.diff(t)))
    n = max(1, int(round(MEAN_WINDOW_S / dt)))
    on = t >= t_motor_s
    tv, vv = t[on], v[on]
    if len(vv) < n:
        return np.zeros(0), np.zeros(0)
    c = np.cumsum(np.concatenate(([0.0], vv)))
    return tv[n - 1:], (c[n:] - c[:-n]) / n  # mean[k] = mean of vv[k : k + n], ending at tv[k + n - 1]


def low_voltage_time(t: np.ndarray, v: np.ndarray, t_motor_s: float,
                     threshold_v: float = LOW_VOLTAGE_V) -> float | None:
    """First time after motor start [s from motor start] at which the trailing `MEAN_WINDOW_S`
    mean is below ``threshold_v``; None if it never is."""
    ends, mean = trailing_means(t, v, t_motor_s)
    below = np.nonzero(mean < threshold_v)[0]
    return None if len(below) == 0 else float(ends[below[0]] - t_motor_s)


RECOVERY_SETTLE_S = 0.2
"""`recovery` starts this long after the motors stop (their spin-down) [s]."""
RECOVERY_WINDOW_S = 0.5
"""Length of the two means `recovery` compares [s]."""


def recovery(t: np.ndarray, v: np.ndarray, t_off_s: float, t_on_s: float) -> float:
    """Rise of the voltage on the ground after a landing [V]: the mean over the last
    `RECOVERY_WINDOW_S` before the motors start again (``t_on_s``, the last 0.1 s left out) − the
    mean over `RECOVERY_WINDOW_S` from `RECOVERY_SETTLE_S` after they stopped (``t_off_s``): the
    polarisation relaxing, the ohmic jump back at motor stop excluded."""
    a = t_off_s + RECOVERY_SETTLE_S
    b = t_on_s - 0.1
    early = (t >= a) & (t < a + RECOVERY_WINDOW_S)
    late = (t >= b - RECOVERY_WINDOW_S) & (t < b)
    return float(np.mean(v[late]) - np.mean(v[early]))


def rmse(v_sim: np.ndarray, v_real: np.ndarray) -> float:
    """Root-mean-square difference [V]."""
    d = np.asarray(v_sim, dtype=float) - np.asarray(v_real, dtype=float)
    return float(np.sqrt(np.mean(d * d)))


@dataclass(frozen=True)
class VbatMetrics:
    """Agreement of one flight's simulated voltage with the logged one (simulated − real)."""

    vbat_rmse_v: float
    """RMSE from motor start to the end of the log [V]."""
    vbat_end_error_v: float
    """End voltage error [V] (mean of the last second)."""
    sag_error_v: float
    """Take-off sag error [V] (`sag`)."""
    low_voltage_time_error_s: float | None
    """Crossing-time error of `LOW_VOLTAGE_V` [s]; None when neither trace crosses. When only one
    crosses, the other is given the end of the log, so the error is a bound (``censored``)."""
    censored: bool = False

    def as_dict(self) -> dict:
        return asdict(self)


def vbat_metrics(t: np.ndarray, v_real: np.ndarray, v_sim: np.ndarray, t_motor_s: float) -> VbatMetrics:
    """All `VbatMetrics` of one flight; ``t``, ``v_real``, ``v_sim`` sampled alike."""
    t = np.asarray(t, dtype=float)
    v_real = np.asarray(v_real, dtype=float)
    v_sim = np.asarray(v_sim, dtype=float)
    on = t >= t_motor_s
    lt_real = low_voltage_time(t, v_real, t_motor_s)
    lt_sim = low_voltage_time(t, v_sim, t_motor_s)
    censored = (lt_real is None) != (lt_sim is None)
    if lt_real is None and lt_sim is None:
        lt_err = None
    else:
        t_end = float(t[-1] - t_motor_s)
        lt_err = (t_end if lt_sim is None else lt_sim) - (t_end if lt_real is None else lt_real)
    return VbatMetrics(
        vbat_rmse_v=rmse(v_sim[on], v_real[on]),
        vbat_end_error_v=end_voltage(t, v_sim) - end_voltage(t, v_real),
        sag_error_v=sag(t, v_sim, t_motor_s) - sag(t, v_real, t_motor_s),
        low_voltage_time_error_s=lt_err,
        censored=censored,
    )


def median_abs(values: list[float | None]) -> float | None:
    """Median of |x| over the values that are not None (None if there are none)."""
    xs = [abs(x) for x in values if x is not None]
    return float(np.median(xs)) if xs else None
