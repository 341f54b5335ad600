"""Files shipped inside the package (sample meshes, example specs), found by name after any install."""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def files(package: str, suffixes) -> dict[str, Path]:
    """The files of ``package`` whose suffix (lower case) is in ``suffixes``, by lower-case file stem."""
    try:
        return {Path(e.name).stem.lower(): Path(str(e)) for e in resources.files(package).iterdir()
                if Path(e.name).suffix.lower() in suffixes}
    except (ModuleNotFoundError, FileNotFoundError):
        return {}
