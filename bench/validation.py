"""docs/validation.md from one command: every dataset flight under ``--data`` replayed and judged.

For every flight of the Crăciun CF2.0 and CrazyPAD CF2.1 datasets found under the ``--data``
folders (`replay_real.find_datasets`), imported with ``cfctl import`` into a temporary folder:

1. ``cfctl replay`` (`cfctl.replay`) with three battery models — (a) the old defaults, the ohmic
   battery ``r_int=0.15&r1=0``; (b) today's defaults (fitted on the Crăciun flights that
   ``sitl/vehicles/cf20_default.yaml`` names); (c) the fitted vehicle: the pack's vehicle file for
   a Crăciun flight (pack by `battery_fit.pack_of`), the airframe's ``crazypad_e8.yaml`` /
   ``crazypad_e9.yaml`` for CrazyPAD (battery shared, motors identified per airframe). Which
   flights each model was fitted on is read from the vehicle files' ``source`` fields
   (`fitted_on`); a row of a flight its model was fitted on is marked and left out of the
   held-out medians, which are judged against the targets (`TARGETS`).
2. ``cfctl identify`` on the CrazyPAD flights (`identify_defects.defect_table`): per-motor
   efficiencies and the damaged-motor ranking.
3. Figures: real vs simulated voltage of the best / median / worst flight by the fitted vehicle's
   RMSE, and the per-model distributions of the metrics.
4. The battery fit of `battery_fit` on the same flights (its reports, no bootstrap) and what the
   data cannot separate (deck current vs capacity, the vehicle mass, a weak motor vs a mass near
   it, the packs without an id, CF2.0 vs CF2.1), each with the numbers computed here.

    PYTHONPATH=. python bench/validation.py --data data [--out docs/validation.md]
        [--figures docs/img/validation] [--jobs N] [--json FILE] [--full-datasets FILE]

``--data`` takes several folders (or one folder above them). ``--json`` writes the medians;
``--full-datasets`` quotes the medians of such a file (a run on the full datasets) in the
document's "Full datasets" paragraph. The whole document and its figures are written each run.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import math
import re
import sys
import tempfile
import textwrap
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "bench")]

import battery_fit as bf  # noqa: E402
from identify_defects import defect_table  # noqa: E402
from replay_real import find_datasets  # noqa: E402

from cfcore.vehicle_file import read_vehicle_file  # noqa: E402
from cfctl.importers import import_logs  # noqa: E402
from cfctl.replay import METRICS, fly_replay, motors_on, plan_replay, profile_for, read_log, summary  # noqa: E402
from cfctl.replay_metrics import low_voltage_time, median_abs, rmse, sag  # noqa: E402
from sitl.battery import current_draw  # noqa: E402
from sitl.config import SitlConfig  # noqa: E402
from sitl.model import ModelParams  # noqa: E402

VEHICLES = ROOT / "sitl" / "vehicles"
DEFAULTS_FILE = VEHICLES / "cf20_default.yaml"
"""Today's defaults as a vehicle file: read for the flights they were fitted on."""
CF21_FILES = {"E8": VEHICLES / "crazypad_e8.yaml", "E9": VEHICLES / "crazypad_e9.yaml"}
"""The CrazyPAD airframes' vehicle files (`battery_fit.py --vehicles`)."""
OLD_OPTIONS = "r_int=0.15&r1=0"
"""The old defaults: the ohmic battery (R 0.15 Ω, no polarisation branch; γ 1, 250 mAh, no deck
current are today's defaults too)."""
MODELS = ("old", "defaults", "fitted")
MODELS_OF = {"craciun": MODELS, "crazypad": MODELS}
"""The models each dataset is replayed with (the Crăciun pack files carry the mass their battery
was fitted at, `battery_fit.MASS_KG`, so (c) flies the current the fit assumed)."""
MODEL_LABEL = {"old": "(a) old defaults", "defaults": "(b) today's defaults", "fitted": "(c) fitted vehicle"}
MODEL_WORDS = {"old": f"(a) old defaults: ohmic battery, sitl:// option {OLD_OPTIONS}",
               "defaults": "(b) today's refit defaults (R0 0.20, R1 0.06 Ω, τ1 6.4 s)",
               "fitted": "(c) fitted vehicle (pack / CF2.1 vehicle file)"}
DATASET_LABEL = {"craciun": "Crăciun CF2.0", "crazypad": "CrazyPAD CF2.1"}
UNIT = {"vbat_rmse_v": "V", "vbat_end_error_v": "V", "sag_error_v": "V", "low_voltage_time_error_s": "s",
        "position_rmse_m": "m", "motor_rmse_pct": "%"}
SHORT = {"vbat_rmse_v": "vbat RMSE", "vbat_end_error_v": "end error", "sag_error_v": "sag error",
         "low_voltage_time_error_s": "3.2 V time error", "position_rmse_m": "position RMSE",
         "motor_rmse_pct": "motor RMSE"}


@dataclass(frozen=True)
class Target:
    dataset: str
    condition: str
    """Only flights of this CrazyPAD condition ("" = all flights of the dataset)."""
    metric: str
    limit: float


TARGETS = (Target("craciun", "", "vbat_rmse_v", 0.06), Target("craciun", "", "vbat_end_error_v", 0.06),
           Target("craciun", "", "sag_error_v", 0.05), Target("craciun", "", "low_voltage_time_error_s", 15.0),
           Target("crazypad", "normal_flight", "motor_rmse_pct", 3.0))
"""Median of |metric| over the held-out flights."""
MASSES_KG = (0.027, 0.034, 0.037)
"""The CF2.0 masses the battery is fitted at (the dataset states none; 34 g is assumed elsewhere)."""
DECK_CURRENTS_A = (0.05, 0.10, 0.20)
"""Deck currents tried against a capacity change (not measured: the decks' draw is not logged)."""


@dataclass(frozen=True)
class Entry:
    """One imported dataset flight."""

    dataset: str
    name: str
    """The imported log's stem (``craciun_19``, ``normal_flight-E8_log00``)."""
    log: Path
    group: str
    """The Crăciun pack (``craciun_pack_a``/``_b``, `battery_fit.pack_of`) or the CrazyPAD condition."""
    airframe: str
    vehicle: Path
    """The fitted vehicle file of model (c)."""


# --- which flights a model was fitted on ----------------------------------------------------------
_FITTED_ON = re.compile(r"fitted on ([^;(]*)")


@functools.cache
def fitted_on(vehicle: Path) -> frozenset[str]:
    """The flights (imported log names) a vehicle file says its parameters were fitted on: the
    list after "fitted on" in each parameter's ``source`` — Crăciun flight numbers
    (``craciun_N``) or CrazyPAD ``condition/E*_log*`` names."""
    names: set[str] = set()
    for p in read_vehicle_file(vehicle).parameters.values():
        for seg in _FITTED_ON.findall(p.source or ""):
            seg = seg.split(" judged")[0]
            names.update(f"craciun_{n}" for n in re.findall(r"(?<![\w.])(\d+)(?![\w.])", seg))
            names.update(m.replace("/", "-") for m in re.findall(r"\w+/E\d+_log\d+", seg))
    return frozenset(names)


def model_fitted_on(model: str, e: Entry) -> bool:
    if model == "old":
        return False
    return e.name in fitted_on(DEFAULTS_FILE if model == "defaults" else e.vehicle)


def models_of(rows: Sequence[dict], ds: str) -> list[str]:
    """The models ``ds``'s flights were replayed with, in `MODELS` order."""
    have = {r["model"] for r in rows if r["dataset"] == ds}
    return [m for m in MODELS if m in have]


# --- the flights ----------------------------------------------------------------------------------
def collect(dirs: Sequence[Path], tmp: Path) -> tuple[list[Entry], dict[str, Path], dict[str, Path]]:
    """Import every dataset under ``dirs`` into ``tmp``: (flights, {dataset: source folder},
    {dataset: folder of its imported logs})."""
    found: dict[str, tuple[str, Path]] = {}
    for d in dirs:
        for name, fmt, src in find_datasets(Path(d)):
            if name in found and found[name][1] != src.resolve():
                raise SystemExit(f"two {name} datasets ({found[name][1]}, {src}): give one")
            found[name] = (fmt, src.resolve())
    if not found:
        raise SystemExit(f"{', '.join(map(str, dirs))}: no Crăciun or CrazyPAD motor_data folder found")
    entries: list[Entry] = []
    imported: dict[str, Path] = {}
    for name, (fmt, src) in found.items():
        out = tmp / name
        written = import_logs(fmt, [str(src)], out)
        imported[name] = out
        if name == "craciun":
            packs = {bf.flight_number(Path(f.name)): f.group for f in bf.load_flights(src)}
            for w in written:
                pack = packs[int(w.path.stem.rsplit("_", 1)[1])]
                entries.append(Entry(name, w.path.stem, w.path, pack, "", VEHICLES / f"{pack}.yaml"))
        else:
            for w in written:
                cond, log = w.path.stem.rsplit("-", 1)
                airframe = log.split("_")[0]
                entries.append(Entry(name, w.path.stem, w.path, cond, airframe, CF21_FILES[airframe]))
    return entries, {k: v[1] for k, v in found.items()}, imported


def _fly(e: Entry, model: str):
    """Plan and fly the replay of ``e`` with ``model``."""
    if model == "old":
        rp = plan_replay(e.log, base_uri=f"sitl://?profile={profile_for(read_log(e.log))}&{OLD_OPTIONS}")
    elif model == "defaults":
        rp = plan_replay(e.log)
    else:
        rp = plan_replay(e.log, vehicle=e.vehicle)
    return rp, fly_replay(rp)


def replay_job(job: tuple[Entry, str]) -> dict:
    """Replay one flight with one model: its metrics and the two voltage traces (every 50 ms,
    time from motor start)."""
    e, model = job
    t0 = time.perf_counter()
    try:
        rp, res = _fly(e, model)
    except Exception as exc:  # noqa: BLE001 — a flight that cannot be replayed is reported, not fatal
        return {"metrics": dict.fromkeys(METRICS), "outcome": f"failed: {type(exc).__name__}: {exc}"[:120],
                "trace": None, "wall_s": round(time.perf_counter() - t0, 2)}
    real, sim = rp.log, res.sim
    on = motors_on(sim)
    shift = rp.t_motor_s - float(sim["t_s"][np.flatnonzero(on)[0]]) if on.any() else 0.0
    trace = {"t_real": real["t_s"][::5] - rp.t_motor_s, "v_real": real["vbat_v"][::5],
             "t_sim": sim["t_s"][::5] + shift - rp.t_motor_s, "v_sim": sim["vbat_v"][::5]}
    return {"metrics": res.metrics, "outcome": res.flight.outcome.value, "trace": trace,
            "wall_s": round(time.perf_counter() - t0, 2)}


class _InProcess:
    """`ProcessPoolExecutor`'s ``map`` in this process."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    @staticmethod
    def map(fn, items):
        return map(fn, items)


def replay_all(entries: Sequence[Entry], jobs: int = 1, models: Sequence[str] = MODELS,
               log: Callable[[str], None] = lambda _msg: None) -> list[dict]:
    """Every flight with every model: one row each (dataset, flight, group, model, ``fitted_on``,
    the `METRICS`, outcome, trace)."""
    work = [(e, m) for e in entries for m in models if m in MODELS_OF[e.dataset]]
    results = []
    with ProcessPoolExecutor(jobs) if jobs > 1 else _InProcess() as ex:
        for w, r in zip(work, ex.map(replay_job, work)):
            results.append(r)
            log(f"replayed {w[0].name} ({w[1]}) in {r['wall_s']} s")
    return [{"dataset": e.dataset, "flight": e.name, "group": e.group, "airframe": e.airframe, "model": m,
             "vehicle": e.vehicle.name if m.startswith("fitted") else "", "fitted_on": model_fitted_on(m, e),
             **r["metrics"], "outcome": r["outcome"], "trace": r["trace"]}
            for (e, m), r in zip(work, results)]


# --- the replay tables ----------------------------------------------------------------------------
def _num(x: float | None, unit: str) -> str:
    return "–" if x is None else f"{x:.{ {'s': 1, '%': 2}.get(unit, 3)}f}"


def _fmt(x: float | None, unit: str = "") -> str:
    if x is None:
        return "–"
    digits = {"s": 1, "%": 2}.get(unit, 3)
    return f"{x:.{digits}f}" + (f" {unit}" if unit else "")


def select(rows: Sequence[dict], dataset: str, model: str, held_out: bool = True, condition: str = "",
           flights: set[str] | None = None) -> list[dict]:
    return [r for r in rows if r["dataset"] == dataset and r["model"] == model
            and not (held_out and r["fitted_on"]) and r["group"].startswith(condition)
            and (flights is None or r["flight"] in flights)]


def held_by_all(rows: Sequence[dict], dataset: str) -> set[str]:
    """The flights of ``dataset`` no model was fitted on."""
    mine = [r for r in rows if r["dataset"] == dataset]
    return {r["flight"] for r in mine} - {r["flight"] for r in mine if r["fitted_on"]}


def medians(rows: Sequence[dict]) -> dict:
    """`cfctl.replay.summary` with the number of flights replayed (a failed replay has no metrics and
    is not counted) and of flights with a 3.2 V time error."""
    return {"flights": sum(r.get("position_rmse_m") is not None for r in rows), **summary(rows),
            "low_voltage_flights": sum(r.get("low_voltage_time_error_s") is not None for r in rows)}


def dataset_medians(rows: Sequence[dict]) -> dict:
    """{dataset: {subset: {model: medians}}}: held out by each model, held out by all three, and for
    CrazyPAD the normal flights."""
    out: dict = {}
    for ds in dict.fromkeys(r["dataset"] for r in rows):
        common = held_by_all(rows, ds)
        ms = models_of(rows, ds)
        sub = {"held out by the model": {m: medians(select(rows, ds, m)) for m in ms},
               "held out by every model": {m: medians(select(rows, ds, m, flights=common)) for m in ms}}
        if ds == "crazypad":
            sub["normal flights, held out by the model"] = {
                m: medians(select(rows, ds, m, condition="normal_flight")) for m in ms}
        out[ds] = sub
    return out


def _metrics_present(rows: Sequence[dict], ds: str) -> list[str]:
    return [k for k in METRICS if any(r.get(k) is not None for r in rows if r["dataset"] == ds)]


def models_section(rows: Sequence[dict]) -> str:
    """Which model was fitted on which of these flights."""
    out = ["## The models and the flights they were fitted on", "",
           "| model | what | fitted on (of the flights here) | held out here |", "| --- | --- | --- | --- |"]
    what = {"old": f"the ohmic battery before the refit: `sitl://?…&{OLD_OPTIONS}` (R 0.15 Ω, no "
                   "polarisation branch, γ 1, 250 mAh); a prior, fitted on nothing",
            "defaults": "today's `ModelParams` defaults (R0 0.20 Ω, R1 0.06 Ω, τ1 6.4 s, γ 1, 250 mAh; "
                        "`sitl/vehicles/cf20_default.yaml` is the same vehicle), fitted on the Crăciun "
                        "flights its file names",
            "fitted": "the flight's own vehicle file: `craciun_pack_a.yaml` / `craciun_pack_b.yaml` by the "
                      "pack rule of `bench/battery_fit.py` (`pack_of`: in-flight voltage noise ≥ 3.4 mV → "
                      "pack B, flown at the 34 g their battery was fitted at); for CrazyPAD the airframe's "
                      "`crazypad_e8.yaml` / `crazypad_e9.yaml` (the CF2.1 battery, and the motor efficiencies, "
                      "effective mass, motor lag and firmware release `cfctl identify` gives of that airframe's "
                      "normal flights); each fitted on the flights its file names"}
    for m in MODELS:
        mine = [r for r in rows if r["model"] == m]
        if not mine:
            continue
        fit = [r["flight"] for r in mine if r["fitted_on"]]
        held = [r["flight"] for r in mine if not r["fitted_on"]]
        out.append(f"| {MODEL_LABEL[m]} | {what[m]} | {', '.join(fit) or 'none'} ({len(fit)}) | {len(held)} |")
    out += ["", "The fitted-on lists are read from the vehicle files' `source` fields (`fitted_on` in "
            "`bench/validation.py`). A row of a flight its model was fitted on is marked **fitted** in the "
            "per-flight tables and is left out of the held-out medians: the medians of a model are judged only "
            "on flights it was not fitted on. The models' held-out sets differ, so each dataset also has the "
            "medians over the flights no model was fitted on (\"held out by every model\").", ""]
    return "\n".join(out)


def medians_section(rows: Sequence[dict], meds: dict) -> str:
    out = ["## Replays: medians of |metric| over held-out flights", "",
           "`cfctl replay` of each flight (`cfctl/replay.py`; metrics `cfctl/replay_metrics.py`, simulated − "
           "real, median of the magnitude over the flights that have the metric; the 3.2 V time error is "
           "given with the number of flights where either trace crosses).", ""]
    for ds, subs in meds.items():
        keys = _metrics_present(rows, ds)
        out += [f"### {DATASET_LABEL[ds]}", "",
                "| flights | model | n | " + " | ".join(SHORT[k] for k in keys) + " |",
                "| --- | --- | --- |" + " --- |" * len(keys)]
        for sub, per_model in subs.items():
            for m, med in per_model.items():
                cells = []
                for k in keys:
                    c = _fmt(med[k], UNIT[k])
                    if k == "low_voltage_time_error_s" and med[k] is not None:
                        c += f" ({med['low_voltage_flights']})"
                    cells.append(c)
                out.append(f"| {sub} | {MODEL_LABEL[m]} | {med['flights']} | " + " | ".join(cells) + " |")
        out.append("")
    return "\n".join(out)


def target_verdicts(meds: dict) -> list[dict]:
    """Per target and model: the held-out median and whether it meets the target."""
    out = []
    for t in TARGETS:
        if t.dataset not in meds:
            continue
        sub = "normal flights, held out by the model" if t.condition else "held out by the model"
        for m, med in meds[t.dataset][sub].items():
            v = med[t.metric]
            out.append({"target": t, "model": m, "value": v, "flights": med["flights"],
                        "met": None if v is None else v <= t.limit})
    return out


def targets_section(meds: dict, heading: str = "## Targets") -> str:
    verdicts = target_verdicts(meds)
    out = [heading, "", "Median of |metric| over each model's held-out flights.", "",
           "| target | flights | " + " | ".join(MODEL_LABEL[m] for m in MODELS) + " |",
           "| --- | --- |" + " --- |" * len(MODELS)]
    for t in TARGETS:
        mine = {v["model"]: v for v in verdicts if v["target"] is t}
        if not mine:
            continue
        where = DATASET_LABEL[t.dataset] + (f", {t.condition}" if t.condition else "")
        cells = ["–" if m not in mine else f"{_fmt(mine[m]['value'], UNIT[t.metric])} ({mine[m]['flights']}): "
                 + ("no data" if mine[m]["met"] is None else "**met**" if mine[m]["met"] else "not met")
                 for m in MODELS]
        out.append(f"| {SHORT[t.metric]} ≤ {t.limit:g} {UNIT[t.metric]} | {where} | " + " | ".join(cells) + " |")
    out.append("")
    for m in ("fitted",):
        mine = [v for v in verdicts if v["model"] == m]
        if mine:
            met = [SHORT[v["target"].metric] for v in mine if v["met"]]
            missed = [SHORT[v["target"].metric] for v in mine if v["met"] is False]
            out.append(f"* {MODEL_LABEL[m]}: met — {', '.join(met) or 'none'}; not met — {', '.join(missed) or 'none'}.")
    out.append("")
    return "\n".join(out)


def per_flight_section(rows: Sequence[dict]) -> str:
    out = ["## Per flight", "",
           "Every flight with every model. **fitted**: the model was fitted on this flight — the row is "
           "not a validation and is left out of the held-out medians.", ""]
    for ds in dict.fromkeys(r["dataset"] for r in rows):
        keys = _metrics_present(rows, ds)
        head = "pack" if ds == "craciun" else "condition"
        out += [f"### {DATASET_LABEL[ds]}", "",
                f"| flight | {head} | model | judged | " + " | ".join(f"{SHORT[k]} [{UNIT[k]}]" for k in keys) + " |",
                "| --- | --- | --- | --- |" + " --- |" * len(keys)]
        for r in (r for r in rows if r["dataset"] == ds):
            judged = "**fitted**" if r["fitted_on"] else "held out"
            if r["outcome"] != "completed":
                judged += f" ({r['outcome']})"
            out.append(f"| {r['flight']} | {r['group']} | {MODEL_LABEL[r['model']]} | {judged} | "
                       + " | ".join(_num(r.get(k), UNIT[k]) for k in keys) + " |")
        out.append("")
    return "\n".join(out)


def replay_sections(rows: Sequence[dict]) -> str:
    """The models, the held-out medians, the targets and the per-flight tables (markdown)."""
    meds = dataset_medians(rows)
    return "\n".join([models_section(rows), medians_section(rows, meds), targets_section(meds),
                      per_flight_section(rows)])


# --- figures --------------------------------------------------------------------------------------
def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def representative(rows: Sequence[dict], ds: str) -> list[tuple[str, dict]]:
    """(best / median / worst, row of the fitted vehicle) by its vbat RMSE over its held-out flights
    (all flights if it has fewer than three held out)."""
    mine = [r for r in select(rows, ds, "fitted") if r.get("vbat_rmse_v") is not None]
    if len(mine) < 3:
        mine = [r for r in select(rows, ds, "fitted", held_out=False) if r.get("vbat_rmse_v") is not None]
    mine.sort(key=lambda r: r["vbat_rmse_v"])
    picks = [("best", mine[0]), ("median", mine[len(mine) // 2]), ("worst", mine[-1])] if mine else []
    seen, out = set(), []
    for label, r in picks:
        if r["flight"] not in seen:
            seen.add(r["flight"])
            out.append((label, r))
    return out


def overlay_figure(rows: Sequence[dict], ds: str, out: Path) -> tuple[Path, list[tuple[str, dict]]]:
    plt = _pyplot()
    picks = representative(rows, ds)
    fig, axes = plt.subplots(len(picks), 1, figsize=(9, 2.6 * len(picks)), squeeze=False)
    style = {"old": dict(color="C3", ls=":"), "defaults": dict(color="C1", ls="--"), "fitted": dict(color="C0")}
    for ax, (label, r) in zip(axes[:, 0], picks):
        tr = r["trace"]
        ax.plot(tr["t_real"], tr["v_real"], color="k", lw=0.9, label="real (logged)")
        for m in models_of(rows, ds):
            other = next(x for x in rows if x["flight"] == r["flight"] and x["model"] == m)
            t = other["trace"]
            if t is None:
                continue
            ax.plot(t["t_sim"], t["v_sim"], lw=1.0, label=f"simulated, {MODEL_WORDS[m]}", **style[m])
        held = "held out" if not r["fitted_on"] else "fitted on it"
        ax.set_title(f"{label}: {r['flight']} ({r['group']}), fitted-vehicle RMSE {r['vbat_rmse_v']:.3f} V, "
                     f"{held}", fontsize=9)
        ax.set_ylabel("battery voltage [V]")
        ax.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("time from motor start [s]")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=2, fontsize=7, frameon=False)
    fig.suptitle(f"{DATASET_LABEL[ds]}: real vs simulated battery voltage", fontsize=10)
    legend_in = 0.16 * math.ceil(len(labels) / 2) + 0.1  # the legend's height [in]
    fig.tight_layout(rect=(0, legend_in / fig.get_figheight(), 1, 1))
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out, picks


def _tick(label: str) -> str:
    """``(c) fitted vehicle`` as ``(c)`` over the words, wrapped narrow enough for four boxes."""
    tag, words = label.split(" ", 1)
    return tag + "\n" + textwrap.fill(words, 11)


def distribution_figure(rows: Sequence[dict], ds: str, out: Path) -> Path:
    plt = _pyplot()
    keys = _metrics_present(rows, ds)
    ncol = 3
    nrow = math.ceil(len(keys) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(11, 3.2 * nrow), squeeze=False)
    rng = np.random.default_rng(0)
    for ax, k in zip(axes.ravel(), keys):
        ms = models_of(rows, ds)
        data = [[abs(r[k]) for r in select(rows, ds, m) if r.get(k) is not None] for m in ms]
        pos = [i + 1 for i, d in enumerate(data) if d]
        ax.boxplot([d for d in data if d], positions=pos, widths=0.5, showfliers=False)
        for i, d in enumerate(data):
            ax.plot(i + 1 + rng.uniform(-0.12, 0.12, len(d)), d, "o", ms=3, alpha=0.6, color=f"C{i}")
        for t in TARGETS:
            if t.dataset == ds and t.metric == k:
                ax.axhline(t.limit, color="g", ls="--", lw=1,
                           label=f"target {t.limit:g} {UNIT[k]}" + (f" ({t.condition})" if t.condition else ""))
                ax.legend(fontsize=7, loc="upper right")
        ax.set_xticks(range(1, len(ms) + 1), [_tick(MODEL_LABEL[m]) for m in ms], fontsize=8)
        ax.set_ylabel(f"|{SHORT[k]}| [{UNIT[k]}]")
        ax.grid(True, axis="y", alpha=0.3)
    for ax in axes.ravel()[len(keys):]:
        ax.set_visible(False)
    fig.suptitle(f"{DATASET_LABEL[ds]}: per-flight |metric| by battery model, held-out flights only "
                 "(box: quartiles; dots: flights)", fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def figures_section(rows: Sequence[dict], fig_dir: Path, doc_dir: Path) -> str:
    fig_dir.mkdir(parents=True, exist_ok=True)
    out = ["## Figures", ""]
    for ds in dict.fromkeys(r["dataset"] for r in rows):
        p1, picks = overlay_figure(rows, ds, fig_dir / f"{ds}_vbat_overlays.png")
        p2 = distribution_figure(rows, ds, fig_dir / f"{ds}_metrics_by_model.png")
        names = ", ".join(f"{label} {r['flight']}" for label, r in picks)
        out += [f"### {DATASET_LABEL[ds]}", "",
                f"![{DATASET_LABEL[ds]}: real vs simulated battery voltage]({_rel(p1, doc_dir)})", "",
                f"Real vs simulated voltage with each model, on the flights that are best, median and "
                f"worst by the fitted vehicle's RMSE over its held-out flights ({names}).", "",
                f"![{DATASET_LABEL[ds]}: metrics by model]({_rel(p2, doc_dir)})", "",
                "The held-out per-flight metrics of each model (each model's own held-out flights).", ""]
    return "\n".join(out)


def _rel(p: Path, base: Path) -> str:
    try:
        return str(p.resolve().relative_to(base.resolve()))
    except ValueError:
        return str(p)


# --- identify -------------------------------------------------------------------------------------
def identify_section(folder: Path) -> tuple[str, list[dict]]:
    base, rows = defect_table(folder)
    out = ["## Identify on the CrazyPAD flights", "",
           "`cfctl identify` (`cfctl/identify.py`; `bench/identify_defects.py` `defect_table`): per flight the "
           "centred-CG motor efficiencies e1…e4 (mean 1) from its steady hover, and divided by the same "
           "airframe's normal flights' (\"vs normal\", renormalised); yaw share = |yaw| / ‖(roll, pitch, yaw)‖ of "
           "the change of the thrust pattern against the normal flights (one weak motor: 0.58; a CG shift: 0). "
           "docs/identify.md explains the method.", ""]
    for af, (normals, b) in base.items():
        out.append(f"* {af} normal flights ({len(normals)}): efficiencies "
                   + ", ".join(f"{x:.3f}" for x in b.motor_efficiency)
                   + f"; effective mass {b.parameters['mass']['value'] * 1000:.2f} g")
    out += ["", "| flight | e1 | e2 | e3 | e4 | vs normal e1 | e2 | e3 | e4 | weakest raw / vs normal | "
            "mass [g] | yaw share |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for f in rows:
        rel = f.get("motor_efficiency_vs_baseline")
        rel_cells = " | ".join(f"{x:.3f}" for x in rel) if rel else " | ".join("–" * 4)
        change = f.get("asymmetry_change_vs_baseline")
        yaw = f"{change['yaw_share']:.2f}" if change else "–"
        out.append(f"| {f['path'].stem} | " + " | ".join(f"{x:.3f}" for x in f["motor_efficiency"])
                   + f" | {rel_cells} | M{f['weakest_motor']} / "
                   + (f"M{f['weakest_motor_vs_baseline']}" if rel else "–")
                   + f" | {f['mass'] * 1000:.2f} | {yaw} |")
    defects = [f for f in rows if f["condition"] != "normal_flight" and f.get("motor_efficiency_vs_baseline")]
    normals = [f for f in rows if f["condition"] == "normal_flight"]
    out += ["", "**Damaged-motor ranking** (every defect of this dataset is on M3, or near it): motors from "
            "the weakest to the strongest by the efficiency vs normal, and M3's deficit "
            "1 − e3 / mean(e1, e2, e4) vs normal; flights by that deficit, largest first.", "",
            "| flight | motors, weakest first (vs normal) | M3's rank | M3 deficit vs normal |", "|---|---|---|---|"]
    for f in sorted(defects, key=lambda f: -m3_deficit(f)):
        rel = f["motor_efficiency_vs_baseline"]
        order = [int(i) + 1 for i in np.argsort(rel)]
        out.append(f"| {f['path'].stem} | {' < '.join(f'M{i}' for i in order)} | {order.index(3) + 1} of 4 | "
                   f"{m3_deficit(f) * 100:.1f} % |")
    k_rel = sum(f["weakest_motor_vs_baseline"] == 3 for f in defects)
    k_raw = sum(f["weakest_motor"] == 3 for f in defects)
    k_norm = sum(f["weakest_motor"] == 3 for f in normals)
    out += ["", f"M3 is the weakest vs normal on {k_rel} of {len(defects)} defect flights; by the raw "
            f"efficiencies on {k_raw} of {len(defects)} — and on {k_norm} of {len(normals)} normal flights, so the "
            "raw ranking shows the airframe, not the defect.", ""]
    return "\n".join(out), rows


def m3_deficit(f: dict) -> float:
    rel = f["motor_efficiency_vs_baseline"]
    return 1.0 - rel[2] / ((rel[0] + rel[1] + rel[3]) / 3.0)


# --- the battery fit (bench/battery_fit.py) -------------------------------------------------------
def _med_row(label: str, judged: str, m: dict, keys: Sequence[str]) -> str:
    return f"| {label} | {judged} | " + " | ".join(_fmt(m.get(k), UNIT.get(k, "V")) for k in keys) + " |"


def low_voltage_slopes(flights: Sequence[bf.Flight], half_s: float = 5.0) -> list[dict]:
    """Per flight whose logged voltage crosses 3.2 V (`low_voltage_time`): the crossing and the
    voltage's fall there [mV/s] (least squares over ±``half_s``)."""
    out = []
    for f in flights:
        tc = low_voltage_time(f.t, f.v, f.t_motor_s)
        if tc is None:
            continue
        w = np.abs(f.t - (f.t_motor_s + tc)) <= half_s
        slope = float(np.polyfit(f.t[w], f.v[w], 1)[0])
        out.append({"flight": f.name, "t_s": tc, "slope_mv_s": -slope * 1000.0})
    return out


def battery_section(cf20: dict | None, cf21: dict | None, cf20_flights: Sequence[bf.Flight] | None = None) -> str:
    out = ["## Battery fit (`bench/battery_fit.py` on these flights)", "",
           "The SITL's battery (`sitl/battery.py`, docs/model.md §1.8) driven by each real flight's current "
           "(CF2.0: the thrust its path needed at an assumed mass; CF2.1: the logged PWM through the SITL's motor "
           "model), fitted on every other flight of each pack / airframe *of the flights given here* and judged "
           "on the others, with the metrics of `cfctl/replay_metrics.py` (simulated − real):", "",
           "* `vbat_rmse_v` — RMSE from motor start to the end of the log;",
           "* `vbat_end_error_v` — mean of the last second;",
           "* `sag_error_v` — sag = rest voltage − mean over 1.5–2.5 s after motor start;",
           "* `low_voltage_time_error_s` — first time the trailing 1 s mean is below 3.2 V (`pm.lowVoltage`); "
           "none when neither crosses; when only one does, the other counts as crossing at the log's end.", "",
           "No bootstrap here (`--boot 0`). On the full datasets these are the tables of docs/model.md §1.8; on "
           "the shipped subset the split is the subset's own, so the sets fitted here are not the shipped "
           "vehicle files (those are judged by the replays above). The shipped vehicle files and the "
           "bootstrap intervals come from (≈ 15 min on one core):", "",
           "    PYTHONPATH=. python bench/battery_fit.py --data PATH --crazypad CRAZYPAD --boot 10 \\",
           "        --vehicles sitl/vehicles --json battery_fit.json", "",
           "with PATH a folder holding the Crăciun dataset's `Real_path/` (or one folder above it), CRAZYPAD one "
           "with the CrazyPAD uSD logs below it; `--mass 0.027` for another mass assumption.", ""]
    keys = bf.METRICS
    if cf20:
        out += [f"CF2.0 (Crăciun), {cf20['mass_kg'] * 1000:.0f} g assumed; packs by {cf20['pack_rule']}.", ""]
        for g, p in cf20["per_pack"].items():
            out.append(f"* {g}: fitted on {', '.join(p['train'])}; judged on {', '.join(p['judged']) or 'none'}")
        out += ["", "| model | judged | " + " | ".join(SHORT[k] for k in keys) + " |", "| --- | --- |" + " --- |" * 4]
        h = cf20["held_out_medians"]
        labels = {"before": "before: ohmic, R 0.15 Ω, 250 mAh", "sitl_defaults": "SITL defaults",
                  "shared_fit": "one shared fit on both packs' training flights", "per_pack": "per pack (fitted here)",
                  "first_2s": "no pack id: R0 from the judged flight's first 2 s (RMSE from 2 s on)",
                  "sitl_defaults_from_2s": "SITL defaults (RMSE from 2 s on)",
                  "per_pack_from_2s": "per pack (RMSE from 2 s on)",
                  "self_fit": "in sample, not a validation: each judged flight fitted on itself (the floor)"}
        for k, label in labels.items():
            for g, m in h[k].items():
                out.append(_med_row(label, f"{g}, {m['flights']}", m, keys))
        out.append("")
    if cf20_flights:
        cross = low_voltage_slopes(cf20_flights)
        if cross:
            sl = [c["slope_mv_s"] for c in cross]
            out += [f"**The 3.2 V time is ill-conditioned here.** The logged voltage (trailing 1 s mean) crosses "
                    f"3.2 V in {len(cross)} of {len(cf20_flights)} flights; around the crossing (±5 s) it falls by "
                    f"{min(sl):.1f}–{max(sl):.1f} mV/s (median {np.median(sl):.1f}; negative: it rises through it), so "
                    f"15 s is {15 * abs(np.median(sl)):.0f} mV of voltage error at the median slope — about a "
                    "flight's whole RMSE — and a crossing that is a manoeuvre dip or censored (only one trace crosses "
                    "before the log ends) moves it by tens of seconds.", ""]
    if cf21:
        keys21 = (*keys, bf.RECOVERY)
        out += [f"CF2.1 (CrazyPAD): fitted on {len(cf21['train'])} logs, judged on {len(cf21['judged'])}; real "
                f"post-landing recovery {_fmt(cf21['real_recovery_v'], 'V')} (median).", "",
                "| model | judged | " + " | ".join(SHORT[k] for k in keys) + " | recovery error |",
                "| --- | --- |" + " --- |" * 5]
        labels21 = {"sitl_defaults": "SITL (CF2.0) defaults", "fit": "fit R0, R1, τ1, γ",
                    "fit_tau1_held": "fit R0, R1, γ, τ1 held at 6.4 s"}
        for k, label in labels21.items():
            m = cf21["held_out_medians"][k]["all"]
            out.append(_med_row(label, f"all, {m['flights']}", m, keys21))
        out.append("")
    return "\n".join(out)


# --- what the data cannot separate ----------------------------------------------------------------
def vehicle_params(path: Path) -> ModelParams:
    return SitlConfig.from_options({"vehicle": str(path)}).model


def deck_vs_capacity(flights: Sequence[bf.Flight]) -> list[dict]:
    """Per pack and deck current I_d: the capacity that keeps the charge's drain, Q·(Ī + I_d)/Ī (Ī the
    pack's mean flight current), and how far that battery's voltage is from the pack file's."""
    out = []
    for g in dict.fromkeys(f.group for f in flights):
        mine = [f for f in flights if f.group == g]
        base = vehicle_params(VEHICLES / f"{g}.yaml")
        i_mean = float(np.mean([np.mean([current_draw(x) for x in f.thrust_n[f.t >= f.t_motor_s]]) for f in mine]))
        sims0 = [bf.simulate(f, base) for f in mine]
        for i_d in DECK_CURRENTS_A:
            q = base.battery_capacity_mah * (i_mean + i_d) / i_mean
            alt = dataclasses.replace(base, battery_extra_current_a=i_d, battery_capacity_mah=q)
            diff, r0, r1 = [], [], []
            for f, s0 in zip(mine, sims0):
                on = f.t >= f.t_motor_s
                s1 = bf.simulate(f, alt)
                diff.append(rmse(s1[on], s0[on]))
                r0.append(rmse(s0[on], f.v[on]))
                r1.append(rmse(s1[on], f.v[on]))
            out.append({"pack": g, "flights": len(mine), "mean_current_a": i_mean, "deck_a": i_d,
                        "capacity_mah": q, "diff_v": float(np.median(diff)), "rmse_file_v": float(np.median(r0)),
                        "rmse_alt_v": float(np.median(r1))})
    return out


def mass_fits(src: Path, cf20_34: dict) -> list[dict]:
    """Per mass and pack: the fitted set and its held-out medians (`battery_fit.fit_packs`), and the
    SITL defaults judged at that mass on the same flights."""
    out = []
    for mass in MASSES_KG:
        flights = bf.load_flights(src, mass)
        packs = cf20_34["per_pack"] if math.isclose(mass, cf20_34["mass_kg"]) else bf.fit_packs(flights)
        held = bf.split(flights)[1]
        d = bf.medians(bf.judge(held, ModelParams()))
        for g, p in packs.items():
            out.append({"mass_kg": mass, "pack": g, **p["fitted"], **bf.medians(p["held_out"]),
                        "judged": len(p["held_out"]), "defaults": d})
    return out


def packs_without_id(flights: Sequence[bf.Flight]) -> dict:
    noise = {g: [bf.voltage_noise(f) for f in flights if f.group == g] for g in dict.fromkeys(f.group for f in flights)}
    step = {g: [bf.takeoff_step_per_ampere(f) for f in flights if f.group == g] for g in noise}
    pairs = sorted((s, g) for g, v in step.items() for s in v)
    best = len(pairs)
    if len(noise) == 2:
        a, b = sorted(noise)  # pack A below, pack B at or above the threshold
        for k in range(len(pairs) + 1):
            wrong = sum(g != a for _, g in pairs[:k]) + sum(g != b for _, g in pairs[k:])
            best = min(best, wrong)
    own, swapped = {}, {}
    packs = list(noise)
    for g in packs:
        others = [x for x in packs if x != g]
        mine = [f for f in flights if f.group == g
                and f"craciun_{bf.flight_number(Path(f.name))}" not in fitted_on(VEHICLES / f"{g}.yaml")]
        if not others or not mine:
            continue
        own[g] = (len(mine), median_abs([r["vbat_rmse_v"] for r in bf.judge(mine, vehicle_params(VEHICLES / f"{g}.yaml"))]))
        swapped[g] = median_abs([r["vbat_rmse_v"]
                                 for r in bf.judge(mine, vehicle_params(VEHICLES / f"{others[0]}.yaml"))])
    return {"noise": noise, "step": step, "step_misassigned": best, "own": own, "swapped": swapped}


def cannot_separate_section(cf20_flights: list[bf.Flight] | None, cf20: dict | None, src20: Path | None,
                            cf21_flights: list[bf.Flight] | None, ident: list[dict] | None,
                            rows: Sequence[dict]) -> str:
    out = ["## What the data cannot separate", ""]
    if cf20_flights:
        out += ["### Deck current vs capacity", "",
                "The CF2.0 logs carry no current: the decks' draw (Loco, Multi-ranger, Qi) is not known, and a "
                "deck current I_d drains the charge as a smaller capacity does. Each pack file's battery driven by "
                "the flights' currents (34 g), against the same with I_d added and the capacity raised to "
                "250 mAh·(Ī + I_d)/Ī (Ī the pack's mean flight current), so the charge drains alike:", "",
                "| pack | Ī [A] | I_d [A] | capacity [mAh] | voltage difference between the two, median RMS | "
                "RMSE to the real flights: file / with I_d |", "| --- | --- | --- | --- | --- | --- |"]
        decks = deck_vs_capacity(cf20_flights)
        for d in decks:
            out.append(f"| {d['pack']} ({d['flights']}) | {d['mean_current_a']:.2f} | {d['deck_a']:.2f} | "
                       f"{d['capacity_mah']:.0f} | {d['diff_v'] * 1000:.1f} mV | {d['rmse_file_v']:.3f} / "
                       f"{d['rmse_alt_v']:.3f} V |")
        worst = max(decks, key=lambda d: d["diff_v"])
        out += ["", f"The two batteries differ by at most {worst['diff_v'] * 1000:.0f} mV (median RMS, "
                f"{worst['pack']}, I_d {worst['deck_a']:.2f} A), against RMSEs to the real flights of "
                f"{min(d['rmse_file_v'] for d in decks):.3f}–{max(d['rmse_file_v'] for d in decks):.3f} V that change "
                f"by at most {max(abs(d['rmse_alt_v'] - d['rmse_file_v']) for d in decks) * 1000:.0f} mV: one "
                "discharge per flight does not tell a deck current from a capacity (the deck current is held at 0, "
                "the capacity at 250 mAh).", ""]
    if cf20 and src20:
        out += ["### Unknown vehicle masses", "",
                "The Crăciun dataset states no mass; the current is the thrust the path needed times the "
                "mass. `battery_fit.fit_packs` at three assumed masses (27 g: a bare CF2.0; 34 g: with the "
                "three decks ≈ 7 g, the assumption elsewhere; 37 g), on these flights' own split:", "",
                "| mass | pack | R0 [Ω] | R1 [Ω] | τ1 [s] | γ | judged | vbat RMSE | end error | sag error | "
                "SITL defaults' RMSE at this mass |", "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
        mf = mass_fits(src20, cf20)
        for m in mf:
            out.append(f"| {m['mass_kg'] * 1000:.0f} g | {m['pack']} | {m['battery_r_int_ohm']:.3f} | "
                       f"{m['battery_r1_ohm']:.3f} | {m['battery_tau1_s']:.1f} | {m['battery_soc_exponent']:.2f} | "
                       f"{m['judged']} | {_fmt(m['vbat_rmse_v'], 'V')} | {_fmt(m['vbat_end_error_v'], 'V')} | "
                       f"{_fmt(m['sag_error_v'], 'V')} | {_fmt(m['defaults']['vbat_rmse_v'], 'V')} |")
        spread = []
        for g in dict.fromkeys(m["pack"] for m in mf):
            mine = [m for m in mf if m["pack"] == g]
            r = [m["vbat_rmse_v"] for m in mine if m["vbat_rmse_v"] is not None]
            spread.append(f"{g}: R0 {mine[0]['battery_r_int_ohm']:.3f} → {mine[-1]['battery_r_int_ohm']:.3f} Ω "
                          f"from {mine[0]['mass_kg'] * 1000:.0f} to {mine[-1]['mass_kg'] * 1000:.0f} g, held-out RMSE "
                          f"within {(max(r) - min(r)) * 1000:.0f} mV" if r else g)
        dft = [m["defaults"]["vbat_rmse_v"] for m in mf]
        out += ["", "The fitted resistances scale with the assumed mass (R·I is what the voltage fixes) while the "
                "fitted sets' held-out figures barely move (" + "; ".join(spread) + "): the voltage cannot tell the "
                f"mass. A fixed set, the SITL defaults, moves from {_fmt(max(dft), 'V')} to {_fmt(min(dft), 'V')}: it "
                "is right at one mass only. The CrazyPAD masses are in the data paper, not the "
                "repository; identify's effective masses of these flights are "
                + (", ".join(f"{f['path'].stem.split('-')[-1]} {f['mass'] * 1000:.1f} g"
                             for f in (ident or []) if f["condition"] == "normal_flight") or "–")
                + " (normal flights; mass over the thrust curve's scale).", ""]
    if ident:
        adds = [f for f in ident if f["condition"].startswith("add_weight") and f.get("motor_efficiency_vs_baseline")]
        props = [f for f in ident if f["condition"].startswith(("cut", "tape")) and f.get("motor_efficiency_vs_baseline")]
        out += ["### A weak motor vs a mass near it", "",
                "In hover a mass off centre and a weaker motor both make the motors' commands unequal; identify "
                "reads the asymmetry as efficiencies with the CG centred. What tells them apart is the yaw part "
                "of the change (a CG shift changes only roll and pitch, yaw share 0; one weak motor 0.58):", "",
                "| flight | M3 vs normal | M3 deficit | weakest vs normal | yaw share | CG shift x, y [mm] |",
                "| --- | --- | --- | --- | --- | --- |"]
        for f in adds + props:
            c = f["asymmetry_change_vs_baseline"]
            out.append(f"| {f['path'].stem} | {f['motor_efficiency_vs_baseline'][2]:.3f} | "
                       f"{m3_deficit(f) * 100:.1f} % | M{f['weakest_motor_vs_baseline']} | {c['yaw_share']:.2f} | "
                       f"{c['cg_x_mm']:+.1f}, {c['cg_y_mm']:+.1f} |")
        if adds and props:
            dp = [m3_deficit(f) * 100 for f in props]
            out += ["", "The propeller defects' M3 deficits span "
                    f"{min(dp):.1f}–{max(dp):.1f} %; the added masses give "
                    + ", ".join(f"{m3_deficit(f) * 100:.1f} % (yaw share {f['asymmetry_change_vs_baseline']['yaw_share']:.2f})"
                                for f in adds)
                    + ". A mass whose change has a yaw part looks like a weak motor; with a mass and an efficiency "
                    "both free the hover gives 3 equations for 5 unknowns, so the split needs the mass (the data "
                    "paper's) or a flight at another attitude.", ""]
    if cf20_flights and cf20:
        p = packs_without_id(cf20_flights)
        out += ["### The two packs without a pack id", "",
                "The dataset does not say which pack flew which flight; `battery_fit.pack_of` splits them by "
                "the in-flight voltage noise. On these flights:", "",
                "| pack | flights | voltage noise [mV] | take-off step per ampere [Ω] | RMSE, own pack file | "
                "RMSE, the other pack's file |", "| --- | --- | --- | --- | --- | --- |"]
        for g in p["noise"]:
            n, s = np.array(p["noise"][g]) * 1000, np.array(p["step"][g])
            own = p["own"].get(g)
            out.append(f"| {g} | {len(n)} | {n.min():.2f}–{n.max():.2f} | {s.min():.3f}–{s.max():.3f} "
                       f"(median {np.median(s):.3f}) | "
                       + (f"{_fmt(own[1], 'V')} ({own[0]} held out) | {_fmt(p['swapped'][g], 'V')} |" if own else "– | – |"))
        f2 = cf20["held_out_medians"]["first_2s"]
        out += ["", f"The take-off step alone, at its best single threshold, puts {p['step_misassigned']} of "
                f"{len(cf20_flights)} flights in the other pack. The last two columns: the battery of each pack's "
                "held-out flights simulated with its own file and with the other pack's. Without a pack id, R0 read from the judged flight's own first 2 s "
                f"(`first_2s`, fitted here) gives a held-out RMSE of {_fmt(f2['all']['vbat_rmse_v'], 'V')} over "
                f"{f2['all']['flights']} flights (from 2 s on).", ""]
    cf21 = [r for r in rows if r["dataset"] == "crazypad"]
    if cf21 and (cf20_flights or any(r["dataset"] == "craciun" for r in rows)):
        out += ["### CF2.0 vs CF2.1", "",
                "Two airframes, two sets of packs, two current models: the CF2.0 current is the thrust the path "
                "needed at an assumed mass, the CF2.1 current the logged PWM through the CF2.0 legacy "
                "propeller's curve and the BC2015 current table. A difference in the fitted battery is any of the "
                "three.", "",
                "| | vehicle file R0 / R1 [Ω] | γ | take-off step per ampere, median [Ω] | real sag, median [V] | "
                "(b) defaults' replay RMSE | (c) fitted vehicle's replay RMSE |", "| --- | --- | --- | --- | --- | --- | --- |"]
        meds = dataset_medians(rows)
        files = {"craciun": [VEHICLES / "craciun_pack_a.yaml", VEHICLES / "craciun_pack_b.yaml"], "crazypad": [CF21_FILES["E8"]]}
        flights = {"craciun": cf20_flights or [], "crazypad": cf21_flights or []}
        step_med: dict[str, float | None] = {}
        for ds in ("craciun", "crazypad"):
            if ds not in meds:
                continue
            ps = [vehicle_params(f) for f in files[ds]]
            fl = flights[ds]
            steps = [bf.takeoff_step_per_ampere(f) for f in fl]
            step_med[ds] = median_abs(steps)
            sags = [sag(f.t, f.v, f.t_motor_s) for f in fl]
            h = meds[ds]["held out by the model"]
            out.append(f"| {DATASET_LABEL[ds]} | " + ", ".join(f"{p.battery_r_int_ohm:.3f} / {p.battery_r1_ohm:.3f}"
                                                              for p in ps)
                       + " | " + ", ".join(f"{p.battery_soc_exponent:.2f}" for p in ps)
                       + f" | {_fmt(median_abs(steps))} | {_fmt(median_abs(sags), 'V')} | "
                       f"{_fmt(h['defaults']['vbat_rmse_v'], 'V')} | {_fmt(h['fitted']['vbat_rmse_v'], 'V')} |")
        if "crazypad" in meds:
            h21 = meds["crazypad"]["held out by the model"]
            a, b = step_med.get("craciun"), step_med.get("crazypad")
            alike = a is not None and b is not None and abs(a - b) <= 0.15 * max(a, b)
            out += ["", f"On the CF2.1 the CF2.0-fitted defaults give {_fmt(h21['defaults']['vbat_rmse_v'], 'V')} "
                    f"held-out replay RMSE, its own file {_fmt(h21['fitted']['vbat_rmse_v'], 'V')}. The take-off step "
                    f"per ampere, which reads the resistance without a fit, is {_fmt(a)} Ω on the CF2.0 and "
                    f"{_fmt(b)} Ω on the CF2.1 — "
                    + ("alike (within 15 %), while the fitted R0 differ: the difference is in how the current is "
                       "modelled as much as in the cells, and these data cannot tell which."
                       if alike else "apart as the fitted R0 are; the current models still differ, and these data "
                       "cannot tell the cells from them."), ""]
    return "\n".join(out)


# --- the document ---------------------------------------------------------------------------------
def full_datasets_section(path: Path | None) -> str:
    out = ["## Full datasets", ""]
    if path is None or not path.is_file():
        out += ["Not quoted in this run (`--full-datasets FILE` quotes the medians of a run on the full "
                "datasets). Run on the full datasets, `bench/battery_fit.py`'s tables are those of docs/model.md "
                "§1.8.", ""]
        return "\n".join(out)
    d = json.loads(path.read_text())
    out += ["**From a run on the full datasets, not the shipped subset** (quoted from "
            f"`{_rel(path, ROOT)}`, which that run wrote with `--json`): `PYTHONPATH=. python bench/validation.py "
            "--data CRACIUN CRAZYPAD/data --jobs 2 --json FILE`, CRACIUN and CRAZYPAD clones of the two datasets' "
            f"repositories (data/README.md); {d['minutes']:.0f} min; "
            f"{', '.join(f'{DATASET_LABEL[k]} {v} flights' for k, v in d['flights'].items())}. Held-out medians "
            "of |metric| per model (each model's own held-out flights):", ""]
    for ds, subs in d["medians"].items():
        keys = [k for k in METRICS if any(m.get(k) is not None for m in subs["held out by the model"].values())]
        out += [f"{DATASET_LABEL[ds]}:", "", "| flights | model | n | " + " | ".join(SHORT[k] for k in keys) + " |",
                "| --- | --- | --- |" + " --- |" * len(keys)]
        for sub, per_model in subs.items():
            for m, med in per_model.items():
                out.append(f"| {sub} | {MODEL_LABEL[m]} | {med['flights']} | "
                           + " | ".join(_fmt(med[k], UNIT[k]) for k in keys) + " |")
        out.append("")
    out.append(targets_section(d["medians"], "**Targets on the full datasets.**"))
    return "\n".join(out)


def build(dirs: Sequence[Path], out: Path, fig_dir: Path, jobs: int, full: Path | None,
          command: str, log: Callable[[str], None], only: Sequence[str] = ()) -> dict:
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="validation-") as tmp:
        entries, sources, imported = collect(dirs, Path(tmp))
        if only:
            entries = [e for e in entries if e.name in only]
        log(f"{len(entries)} flights imported; replaying each with its dataset's models …")
        rows = replay_all(entries, jobs, log=log)
        ident_text, ident = ("", None)
        if "crazypad" in imported:
            log("identify on the CrazyPAD flights …")
            ident_text, ident = identify_section(imported["crazypad"])
    cf20 = cf21 = None
    cf20_flights = cf21_flights = None
    if "craciun" in sources:
        log("battery fit, CF2.0 …")
        cf20 = bf.craciun_report(sources["craciun"], bf.MASS_KG, 0, bf.STEP_WINDOW_S, log)
        cf20_flights = bf.load_flights(sources["craciun"])
    if "crazypad" in sources:
        log("battery fit, CF2.1 …")
        cf21 = bf.crazypad_report(sources["crazypad"], 0, log)
        cf21_flights = bf.load_crazypad(sources["crazypad"])
    log("what the data cannot separate …")
    cannot = cannot_separate_section(cf20_flights, cf20, sources.get("craciun"), cf21_flights, ident, rows)
    figs = figures_section(rows, fig_dir, out.parent)
    minutes = (time.perf_counter() - t0) / 60.0
    n = {ds: len({r["flight"] for r in rows if r["dataset"] == ds}) for ds in dict.fromkeys(r["dataset"] for r in rows)}
    head = ["# Validation against real flights", "",
            f"*Generated by `{command}` ({minutes:.0f} min"
            + (f", {jobs} replay processes" if jobs > 1 else ", one process") + "); do not edit by hand: rerun it.*", "",
            "Every flight of the datasets given (" + ", ".join(f"{DATASET_LABEL[k]}: {v} flights" for k, v in n.items())
            + "; data/README.md) is imported (`cfctl import`), replayed in the SITL (`cfctl replay`) with three "
            "battery models (the Crăciun flights with a fourth, diagnostic one) and judged against the validation targets (the Targets section) on flights the model was not fitted on; the "
            "CrazyPAD flights are also identified (`cfctl identify`). The shipped `data/` is a subset: run on the "
            "full datasets, the battery fit's tables below are those of `bench/battery_fit.py` in docs/model.md "
            "§1.8 (there with the bootstrap), and the full-dataset medians are quoted at the end.", ""]
    doc = "\n".join(head) + "\n" + replay_sections(rows) + "\n" + figs + "\n" + ident_text + "\n" \
        + battery_section(cf20, cf21, cf20_flights) + "\n" + cannot + "\n" + full_datasets_section(full)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(doc.rstrip() + "\n")
    meds = dataset_medians(rows)
    verdicts = [{"metric": v["target"].metric, "dataset": v["target"].dataset, "value": v["value"], "met": v["met"]}
                for v in target_verdicts(meds) if v["model"] == "fitted"]
    return {"command": command, "minutes": round(minutes, 1), "flights": n, "medians": meds, "verdicts": verdicts}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, nargs="+", default=[Path("data")],
                    help="folders holding the datasets, or one folder above them (default data)")
    ap.add_argument("--out", type=Path, default=Path("docs/validation.md"))
    ap.add_argument("--figures", type=Path, default=Path("docs/img/validation"))
    ap.add_argument("--jobs", type=int, default=1, help="replay processes (default 1)")
    ap.add_argument("--json", type=Path, help="also write the medians and verdicts here")
    ap.add_argument("--full-datasets", type=Path,
                    help="quote the medians of this --json of a full-dataset run")
    ap.add_argument("--flights", nargs="+", default=(), metavar="NAME",
                    help="replay only these imported flights (e.g. craciun_19): a quick look, not the document")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()

    def log(msg: str) -> None:
        print(f"[{time.perf_counter() - t0:6.0f} s] {msg}", file=sys.stderr, flush=True)

    words = ["PYTHONPATH=. python bench/validation.py --data", *map(str, args.data)]
    if args.out != Path("docs/validation.md"):
        words += ["--out", str(args.out)]
    if args.figures != Path("docs/img/validation"):
        words += ["--figures", str(args.figures)]
    if args.jobs != 1:
        words += ["--jobs", str(args.jobs)]
    if args.full_datasets:
        words += ["--full-datasets", str(args.full_datasets)]
    if args.flights:
        words += ["--flights", *args.flights]
    summary_ = build(args.data, args.out, args.figures, args.jobs, args.full_datasets, " ".join(words), log,
                     args.flights)
    if args.json:
        args.json.write_text(json.dumps(summary_, indent=1) + "\n")
    log(f"wrote {args.out} and its figures in {args.figures}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
