"""``cfctl params push|pull|diff FILE``: firmware parameters ↔ a file, verified by read-back."""

from __future__ import annotations

import argparse
from pathlib import Path

from rich.console import Console
from rich.table import Table

from cfcore.errors import InputError
from cfctl.commands.argtypes import real


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser("params", help="push/pull/diff firmware parameters",
                       description="Write (push), read (pull) or compare (diff) the firmware "
                                   "parameters named in FILE. Exit 1 if a push does not read "
                                   "back or a diff finds differences.")
    p.add_argument("action", choices=["push", "pull", "diff"],
                   help="push: write FILE's values and read them back; pull: read them into FILE; "
                        "diff: compare FILE with the vehicle")
    p.add_argument("file", help="YAML/JSON: `group.name: value` (or grouped), or a gains file; "
                                "pull into a new file writes every ctrlFtsmc parameter as a gains file")
    p.add_argument("--uri", default=None, help="link URI (default $CFCTL_URI or sitl://)")
    p.add_argument("--connect-timeout", type=real(0.1, 60.0, "s"), default=None,
                   help="seconds to reach the firmware's TOCs and first telemetry (default 15, as "
                        "`cfctl fly`: a first connection without TOC cache downloads every entry, "
                        "≈ 6 s to a served flowdeck vehicle)")
    return p


def _table(rows, title: str) -> Table:
    table = Table("parameter", "file", "firmware", "", title=title)
    for r in rows:
        mark = "[green]=[/]" if r.equal else f"[red]{r.error or '≠'}[/]"
        table.add_row(r.name, f"{r.file_value:g}", f"{r.firmware_value:g}", mark)
    return table


def run(args) -> int:
    from cfctl import paramsync
    from cfctl.link import open_link

    path = Path(args.file)
    if args.action == "pull" and not path.exists():
        from cfctl.outputpath import output_file

        output_file(path, "FILE")  # a new file: every ctrlFtsmc parameter, as a gains file
        values = {}
    else:
        values = paramsync.load_values(path)
    console = Console()
    options = {"connect_timeout_s": args.connect_timeout} if args.connect_timeout is not None and (
        args.uri or "").split("://")[0] in ("udp", "radio", "usb") else {}
    link = open_link(args.uri, **options)
    try:
        if args.action == "push":
            results = paramsync.push(link, values)
            console.print(_table(results, f"pushed {len(results)} parameters (read back)"))
            return 0
        if args.action == "pull":
            pulled = paramsync.pull_file(link, path)
            console.print(f"read {len(pulled)} parameters into {path}")
            return 0
        rows = paramsync.diff(link, values)
        console.print(_table(rows, f"{sum(not r.equal for r in rows)} of {len(rows)} differ"))
        return 0 if all(r.equal for r in rows) else 1
    finally:
        link.close()
