"""`cfctl fly` under faults from outside: SIGTERM, SIGHUP, SIGINT mid-flight and a disk that fills
mid-flight. Each must send the stop, leave every CSV row whole and the sidecar in a final state,
and exit with its documented code. A second cflib client on a served port is refused."""

from __future__ import annotations

import contextlib
import errno
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from cfcore.errors import LinkError
from cfctl.cli import main
from cfctl.flightlog import meta_path_for
from tests.signals import default_signal_handling

ROOT = Path(__file__).resolve().parents[2]
MISSION = str(ROOT / "missions" / "hover.yaml")
FINAL = {"completed", "aborted", "link_lost", "interrupted", "terminated", "error"}


def assert_whole(csv_path: Path) -> list[str]:
    """Every line of the CSV has the header's number of fields and ends in CRLF."""
    data = csv_path.read_bytes()
    assert data.endswith(b"\r\n"), data[-80:]
    lines = data.decode().split("\r\n")[:-1]
    width = lines[0].count(",")
    bad = [i for i, line in enumerate(lines) if line.count(",") != width]
    assert not bad, (bad[:3], lines[bad[0]][:120])
    return lines


def sidecar(csv_path: Path) -> dict:
    return yaml.safe_load(meta_path_for(csv_path).read_text())


SIGNALS = (("SIGTERM", 143, "terminated"), ("SIGHUP", 143, "terminated"), ("SIGINT", 130, "interrupted"))


def test_signals_mid_flight_stop_and_close_the_log(tmp_path):
    """One flight per signal, side by side (real time, a 14.5 s flight: the signal lands in the
    air however busy the machine). The children get the default dispositions: a background test
    run may ignore SIGINT/SIGHUP, and cfctl keeps an ignored signal ignored."""
    flights = {}
    for signame, _, _ in SIGNALS:
        log = tmp_path / f"{signame}.csv"
        flights[signame] = (log, subprocess.Popen(
            [sys.executable, "-m", "cfctl", "fly", MISSION, "--no-live", "--uri", "sitl://?realtime=1",
             "--log", str(log)], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            env=dict(os.environ, PYTHONUNBUFFERED="1"),
            preexec_fn=default_signal_handling))
    deadline = time.monotonic() + 40
    pending = dict(flights)
    while pending and time.monotonic() < deadline:
        for signame, (log, proc) in list(pending.items()):
            assert proc.poll() is None, f"{signame}: the flight ended before the signal"
            if log.exists() and log.read_bytes().count(b"\n") > 150:  # 1.5 s into the take-off
                proc.send_signal(getattr(signal, signame))
                del pending[signame]
        time.sleep(0.05)
    assert not pending, f"never in the air: {sorted(pending)}"
    for signame, code, outcome in SIGNALS:
        log, proc = flights[signame]
        out, err = proc.communicate(timeout=30)
        assert proc.returncode == code, (signame, err)
        assert "Traceback" not in err and "internal error" not in err, err
        lines = assert_whole(log)
        meta = sidecar(log)
        assert meta["outcome"] == outcome, signame
        assert meta["rows"] == len(lines) - 1 >= 150
        assert meta["stop_setpoints_sent"] >= 1
        if signame != "SIGINT":
            assert signame in meta["reason"]


class FullDisk:
    """A raw file that accepts ``budget`` bytes, then writes part of the next buffer and fails
    with ENOSPC, as a full file system does."""

    def __init__(self, raw, budget: int):
        self._raw = raw
        self.budget = budget

    def write(self, data: bytes) -> int:
        if self.budget <= 0:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        if len(data) > self.budget:  # a short write of what still fits
            n = self._raw.write(data[: self.budget])
            self.budget = 0
            return n
        self.budget -= len(data)
        return self._raw.write(data)

    def __getattr__(self, name):
        return getattr(self._raw, name)


def test_disk_full_mid_flight_stops_whole_rows_final_sidecar(tmp_path, monkeypatch, capsys):
    import cfctl.flightlog as flightlog

    log = tmp_path / "full.csv"
    real_open = open

    def opener(path, mode="r", *args, **kwargs):
        f = real_open(path, mode, *args, **kwargs)
        return FullDisk(f, 60_000) if str(path) == str(log) else f

    monkeypatch.setattr(flightlog, "open", opener, raising=False)
    monkeypatch.setenv("COLUMNS", "1000")  # the console would wrap the long tmp path mid-name
    code = main(["fly", MISSION, "--no-live", "--log", str(log)])
    err = capsys.readouterr().err
    assert code == 1, err
    assert "full.csv" in err and "No space left on device" in err, err
    assert "internal error" not in err and "Traceback" not in err
    lines = assert_whole(log)
    meta = sidecar(log)
    assert meta["outcome"] == "aborted"
    assert "No space left on device" in meta["reason"]
    assert meta["rows"] == len(lines) - 1 > 10
    assert meta["stop_setpoints_sent"] >= 1


@contextlib.contextmanager
def _small_tmpfs(where: Path, size: str):
    """A tmpfs of ``size`` mounted at ``where`` for the block (skips where mounting is refused)."""
    where.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)],
                      capture_output=True).returncode != 0:
        pytest.skip("tmpfs mount not permitted here")
    try:
        yield where
    finally:
        subprocess.run(["umount", str(where)], check=False)


@pytest.mark.skipif(os.geteuid() != 0 or not shutil.which("mount"), reason="needs root to mount a tmpfs")
def test_disk_full_on_a_real_small_tmpfs(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "1000")  # one line per message, however long the tmp path
    with _small_tmpfs(tmp_path / "small", "96k") as mnt:
        log = mnt / "f.csv"
        code = main(["fly", MISSION, "--no-live", "--log", str(log)])
        err = capsys.readouterr().err
        assert code == 1, err
        assert "No space left on device" in err
        lines = assert_whole(log)
        meta = sidecar(log)  # written into the room the first sidecar reserved
        assert meta["outcome"] == "aborted" and meta["rows"] == len(lines) - 1
        assert meta["stop_setpoints_sent"] >= 1


def _refused_before_the_flight(log: Path, capsys, code: int) -> None:
    """A disk full when the flight starts: exit 2, one error line naming the log, and no CSV and no
    sidecar left behind (nothing that could pass for a flight log)."""
    from cfctl.flightlog import meta_path_for

    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == 2, err
    errors = [line for line in lines if line.startswith("cfctl: ")]  # the params' warning aside
    assert len(errors) == 1 and log.name in errors[0] and "Traceback" not in err, err
    assert not log.exists() and not meta_path_for(log).exists()
    assert not meta_path_for(log).with_name(meta_path_for(log).name + ".tmp").exists()


@pytest.mark.parametrize("budget", [0, 40], ids=["first-write", "inside-the-header"])
def test_disk_full_before_the_first_row_leaves_nothing(tmp_path, monkeypatch, capsys, budget):
    import cfctl.flightlog as flightlog

    log = tmp_path / "full.csv"
    meta = flightlog.meta_path_for(log)
    meta.write_text("outcome: completed\n")  # an earlier flight's sidecar under this name
    real_open = open

    def opener(path, mode="r", *args, **kwargs):
        f = real_open(path, mode, *args, **kwargs)
        return FullDisk(f, budget) if str(path) == str(log) else f

    monkeypatch.setattr(flightlog, "open", opener, raising=False)
    monkeypatch.setenv("COLUMNS", "1000")  # the console would wrap the long tmp path mid-name
    code = main(["fly", MISSION, "--no-live", "--log", str(log)])
    _refused_before_the_flight(log, capsys, code)


def test_disk_full_for_the_sidecar_leaves_nothing(tmp_path, monkeypatch, capsys):
    """The header fits, the sidecar (and its reserved room) does not."""
    import cfctl.flightlog as flightlog

    log = tmp_path / "full.csv"
    real_open = open

    def opener(path, mode="r", *args, **kwargs):
        if str(path).endswith(".tmp"):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real_open(path, mode, *args, **kwargs)

    monkeypatch.setattr(flightlog, "open", opener, raising=False)
    monkeypatch.setenv("COLUMNS", "1000")  # the console would wrap the long tmp path mid-name
    code = main(["fly", MISSION, "--no-live", "--log", str(log)])
    _refused_before_the_flight(log, capsys, code)


@pytest.mark.skipif(os.geteuid() != 0 or not shutil.which("mount"), reason="needs root to mount a tmpfs")
def test_a_tmpfs_full_before_the_flight_leaves_nothing(tmp_path, capsys):
    with _small_tmpfs(tmp_path / "tiny", "16k") as mnt:
        with open(mnt / "filler", "wb", buffering=0) as f:  # fill it to the last byte
            try:
                for _ in range(64):  # 16 KiB in 4 KiB writes, then one byte at a time is refused
                    f.write(b"x" * 4096)
                while f.write(b"x"):
                    pass
            except OSError:
                pass
        log = mnt / "f.csv"
        code = main(["fly", MISSION, "--no-live", "--log", str(log)])
        _refused_before_the_flight(log, capsys, code)


def test_a_second_cflib_client_is_refused_and_the_first_keeps_flying():
    from cfctl.link.cflib_link import CflibLink
    from sitl.server import CrtpServer

    with CrtpServer(port=0) as server, CflibLink(server.uris[0], connect_timeout_s=60.0) as first:
        with pytest.raises(LinkError):
            CflibLink(server.uris[0], connect_timeout_s=1.5)
        assert server.endpoints[0].refused_datagrams > 0
        first.sleep_until(first.now() + 0.3)
        assert first.health().telemetry_age_s < 0.3
        first.set_param("stabilizer.controller", 1)
        assert first.get_param("stabilizer.controller") == 1


def _runner(tmp_path, controller=None):
    from cfctl.controllers import load_controller_params, make_host_controller
    from cfctl.flight import FlightOptions, FlightRunner
    from cfctl.link import open_link
    from cfctl.mission import load_mission

    link = open_link("sitl://")
    ctl = controller or make_host_controller("ftsmc", load_controller_params(ROOT / "firmware_params" /
                                                                             "target-4s.yaml"))
    return link, FlightRunner(link, load_mission(MISSION), tmp_path / "f.csv", FlightOptions(), ctl)


class _AlwaysFallingBack:
    """Wraps the host FTSMC; from mission time ``after_s`` on it reports its fallback every tick
    (what ``alpha1: .inf`` did before such gains were refused)."""

    def __init__(self, inner, after_s: float):
        self.inner, self.after_s, self.t = inner, after_s, 0.0
        self.DIAGNOSTIC_KEYS = inner.DIAGNOSTIC_KEYS

    def reset(self, meas):
        self.inner.reset(meas)

    def step(self, ref, meas, dt):
        self.t += dt
        roll, pitch, yawrate, thrust, diag = self.inner.step(ref, meas, dt)
        if self.t >= self.after_s:
            diag = {**diag, "fallback": 1.0}
        return roll, pitch, yawrate, thrust, diag


def test_a_persistent_controller_fallback_aborts(tmp_path):
    from cfctl.controllers import load_controller_params, make_host_controller
    from cfctl.flight import Outcome

    inner = make_host_controller("ftsmc", load_controller_params(ROOT / "firmware_params" / "target-4s.yaml"))
    link, runner = _runner(tmp_path, _AlwaysFallingBack(inner, after_s=2.0))
    result = runner.run()
    link.close()
    assert result.outcome is Outcome.ABORTED and result.exit_code == 1
    assert "fallback" in result.reason and "0.2" in result.reason and result.kind == "fallback"
    meta = sidecar(tmp_path / "f.csv")
    assert meta["outcome"] == "aborted" and meta["stop_setpoints_sent"] >= 1
    fallback = [line.split(",") for line in assert_whole(tmp_path / "f.csv")]
    col = fallback[0].index("fallback")
    flagged = [r for r in fallback[1:] if r[col] == "1.0"]
    assert 15 <= len(flagged) <= 25  # 0.2 s at 100 Hz, then the abort


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), float("-inf")])
def test_a_non_finite_attitude_aborts_instead_of_passing_the_tilt_rule(tmp_path, bad):
    import dataclasses

    from cfctl.flight import Outcome

    link, runner = _runner(tmp_path)
    real_state = link.state

    def corrupted():
        s = real_state()
        if s is not None and runner.snapshot.phase == "mission" and runner.snapshot.mission_t_s > 1.0:
            return dataclasses.replace(s, roll_rad=bad)
        return s

    link.state = corrupted
    result = runner.run()
    assert result.outcome is Outcome.ABORTED and result.exit_code == 1
    assert "non-finite state: roll_rad" in result.reason and result.kind == "non_finite"
    link.sleep_until(link.now() + 0.2)
    assert real_state().motor_cmd == (0, 0, 0, 0)
    link.close()
    assert sidecar(tmp_path / "f.csv")["outcome"] == "aborted"


def test_a_mission_name_cannot_place_the_log_outside_logs(tmp_path, monkeypatch):
    work = tmp_path / "a" / "b"
    work.mkdir(parents=True)
    monkeypatch.chdir(work)
    mission = work / "m.yaml"
    mission.write_text(yaml.safe_dump({"version": 1, "name": "../../escaped", "start": {"z": 0.0},
                                       "segments": [{"kind": "hold", "duration_s": 0.2}]}))
    assert main(["fly", str(mission), "--no-live"]) == 0
    written = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*.csv"))
    assert len(written) == 1 and written[0].parts[:3] == ("a", "b", "logs"), written
    assert written[0].name.startswith("escaped-")


@pytest.mark.parametrize("vehicle_gains", ["target-4s.yaml", None])
def test_onboard_mode_refuses_firmware_gains_other_than_the_file(tmp_path, capsys, vehicle_gains):
    """Over a real link the onboard cascade flies the firmware's ctrlFtsmc.* values: a vehicle
    with other gains (or without the app) is refused before take-off, exit 2."""
    from cfctl.controllers import load_controller_params
    from sitl.server import CrtpServer
    from sitl.target import onboard_controller

    oot = None
    if vehicle_gains:
        params = load_controller_params(ROOT / "firmware_params" / vehicle_gains)
        oot = lambda: onboard_controller(params.gains)  # noqa: E731
    with CrtpServer(port=0, oot_factory=oot, uri_options="profile=ideal") as srv:
        # past the preflight (its own app check is tests/integration/test_preflight.py), so the
        # gains read-back itself is what refuses
        code = main(["fly", MISSION, "--uri", srv.uris[0], "--mode", "onboard", "--no-live",
                     "--skip-preflight", "--log", str(tmp_path / "f.csv")])
        assert srv.vehicles[0].body.z < 0.02  # no take-off
    err = capsys.readouterr().err
    assert code == 2, err
    line = err.strip().splitlines()[-1]
    assert "ctrlFtsmc." in line and ("paper.yaml" in line if vehicle_gains else "export-c" in line), line
    assert not (tmp_path / "f.csv").exists()
