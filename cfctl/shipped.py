"""Files shipped with cfctl (parameter sets, missions), found in a checkout or an installation."""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def shipped_file(folder: str, name: str) -> Path:
    """``folder/name`` from the working directory, the installed package data
    (``cfctl.<folder>``) or the source checkout, first found; else the working-directory path."""
    local = Path(folder) / name
    candidates = [local]
    try:
        candidates.append(Path(str(resources.files(f"cfctl.{folder}") / name)))
    except ModuleNotFoundError:  # running from a checkout or an editable install
        pass
    candidates.append(Path(__file__).resolve().parent.parent / folder / name)
    return next((c for c in candidates if c.is_file()), local)
