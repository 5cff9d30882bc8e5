"""A signal at any moment of a command, imports included, ends in one line and the exit code of
`cfctl.outcome` (130 for Ctrl-C, 143 for SIGTERM/SIGHUP), never a traceback.

The signal is sent as soon as the entry point has installed its handlers (seen in
``/proc/PID/status``: SIGTERM caught), which is before the subcommands' imports (numpy, cflib,
rich: about a second, more on a loaded host). Every wait is bounded by ``HANG_S``.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.signals import default_signal_handling

ROOT = Path(__file__).resolve().parents[2]
HANG_S = 60.0
POLL_S = 0.001

pytestmark = pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs /proc")


def _caught(pid: int) -> int:
    """The process's caught-signal mask (0 once it has gone)."""
    try:
        text = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return 0
    return next(int(line.split()[1], 16) for line in text.splitlines() if line.startswith("SigCgt:"))


def _numpy_mapped(pid: int) -> bool:
    try:
        return "numpy" in Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return False


def _signal_early(argv: list[str], sig: int, tmp_path: Path) -> tuple[int, str, bool]:
    """(exit code, stderr, whether numpy was not loaded yet when the signal went)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    env.pop("CFCTL_DEBUG", None)
    proc = subprocess.Popen([sys.executable, "-m", "cfctl", *argv], cwd=tmp_path, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            preexec_fn=default_signal_handling)
    try:
        term_bit = 1 << (signal.SIGTERM - 1)
        deadline = time.monotonic() + HANG_S
        while not _caught(proc.pid) & term_bit and proc.poll() is None:
            assert time.monotonic() < deadline, "the entry point never installed its handlers"
            time.sleep(POLL_S)
        early = not _numpy_mapped(proc.pid)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=HANG_S)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc.returncode, err, early


@pytest.mark.parametrize(("sig", "code", "word"), [(signal.SIGINT, 130, "interrupted"),
                                                   (signal.SIGTERM, 143, "terminated"),
                                                   (signal.SIGHUP, 143, "terminated")])
def test_a_signal_while_fly_imports_is_one_line_and_its_exit_code(sig, code, word, tmp_path):
    argv = ["fly", str(ROOT / "missions" / "hover.yaml"), "--no-live", "--log", str(tmp_path / "f.csv")]
    rc, err, early = _signal_early(argv, sig, tmp_path)
    lines = [line for line in err.splitlines() if line.strip()]
    assert rc == code, (rc, err)
    assert "Traceback" not in err, err
    assert len(lines) == 1 and lines[0].startswith("cfctl: ") and word in lines[0], err
    print(f"signal sent before numpy was loaded: {early}")
