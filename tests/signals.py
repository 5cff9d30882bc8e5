"""Child processes that take the signals a test sends them, however the suite was started."""

from __future__ import annotations

import signal

SENT_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def default_signal_handling() -> None:
    """``preexec_fn`` of a child a test signals. A suite started as a background job ignores
    SIGINT and one under ``nohup`` SIGHUP; the child inherits that, and cfctl rightly keeps an
    ignored signal ignored, so the signal the test sends would never arrive."""
    for sig in SENT_SIGNALS:
        signal.signal(sig, signal.SIG_DFL)
