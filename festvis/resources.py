"""Finding the data that ships with festvis (phone sets, viseme maps, the generic head).

The TOML data live at the top of the source tree (``lexicon/``, ``viseme_maps/``)
and are force-included into the wheel as ``festvis/_data/<kind>/``. This module is
the one place that knows both locations; nothing else builds such paths.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

from .errors import UsageError

_PACKAGE_DIR = Path(__file__).resolve().parent
DATA_KINDS = ("lexicon", "viseme_maps")


@cache
def data_dir(kind: str) -> Path:
    """Return the directory holding the shipped data of ``kind``.

    Parameters
    ----------
    kind
        ``"lexicon"`` or ``"viseme_maps"``.

    Returns
    -------
    Path
        ``festvis/_data/<kind>`` in an installed wheel, ``<source>/<kind>`` in a
        source checkout or editable install.
    """
    if kind not in DATA_KINDS:
        raise ValueError(f"unknown data kind {kind!r}; expected one of {DATA_KINDS}")
    for candidate in (_PACKAGE_DIR / "_data" / kind, _PACKAGE_DIR.parent / kind):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(f"festvis data directory {kind!r} is missing from the installation")


def data_file(kind: str, name: str, suffix: str = ".toml") -> Path:
    """Return the path of the shipped data file ``name`` of ``kind``.

    Raises
    ------
    UsageError
        If there is no such file; the message lists the available names.
    """
    path = data_dir(kind) / f"{name}{suffix}"
    if not path.is_file():
        raise UsageError(f"no {kind.replace('_', ' ')} named {name!r}; available: "
                         + ", ".join(available(kind, suffix)))
    return path


def available(kind: str, suffix: str = ".toml") -> list[str]:
    """List the names of the shipped data files of ``kind``."""
    return sorted(p.name[: -len(suffix)] for p in data_dir(kind).glob(f"*{suffix}"))


def asset_path(name: str) -> Path:
    """Return the path of a binary asset inside the package (e.g. the generic head)."""
    return _PACKAGE_DIR / "assets" / name
