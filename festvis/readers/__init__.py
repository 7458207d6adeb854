"""Reading phone segmentations: one module per format, chosen by the content.

:func:`read` takes a path (or ``"-"`` for standard input), decodes it
(:mod:`festvis.readers._text`), decides the format from the content (the file
extension only breaks ties) and returns an :class:`~festvis.segments.Utterance`
with the labels as written. :func:`festvis.phonesets.canonicalize` then maps the
labels onto German SAMPA.

Formats (:data:`FORMATS`):

``festival-segs``
    xlabel/ESPS label files: Festival ``utt.save.segs``, EMU ``.lab``/``.MAU``.
``est-utt``
    Festival EST utterance files (``utt.save``).
``pho``
    MBROLA ``.pho`` files.
``textgrid``
    Praat TextGrids, long or short text format, UTF-8 or UTF-16.
``htk``
    HTK label files (100 ns units), HTS full-context labels.
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from types import ModuleType

from ..errors import FestvisError, InputError, UsageError
from ..fileio import read_input_bytes
from ..segments import Utterance
from . import est_utt, htk, pho, textgrid, xlabel
from ._text import Text, decode

_READERS: dict[str, ModuleType] = {
    "festival-segs": xlabel,
    "est-utt": est_utt,
    "pho": pho,
    "textgrid": textgrid,
    "htk": htk,
}
#: The format names :func:`read` accepts.
FORMATS: tuple[str, ...] = tuple(_READERS)
#: Other names users may give with ``--format``.
ALIASES = {"xlabel": "festival-segs", "segs": "festival-segs", "esps": "festival-segs",
           "lab": "htk", "mbrola": "pho", "utt": "est-utt", "est": "est-utt",
           "praat": "textgrid", "tg": "textgrid", "hts": "htk"}
_EXTENSIONS = {".pho": "pho", ".textgrid": "textgrid", ".utt": "est-utt",
               ".segs": "festival-segs", ".mau": "festival-segs", ".lab": "htk"}

_HTK_LINE = re.compile(r"^\s*[-+]?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?\s+[-+]?\d+(?:\.\d*)?"
                       r"(?:[eE][-+]?\d+)?\s+\S")
_PHO_LINE = re.compile(r"^\s*[^\s;#\d.+-][^\s;]*\s+[-+]?(?:\d+\.?\d*|\.\d+)(?:\s|$|\()")


def sniff(text: str, path: str | os.PathLike[str] | None = None) -> str | None:
    """Decide the format of decoded text; ``None`` when nothing fits.

    The content decides: Praat's ``ooTextFile`` header, ``EST_File utterance``, an
    xlabel header ending in ``#``, HTK lines ``start end label``, MBROLA lines
    ``phone duration ...``. The extension of ``path`` only breaks ties.
    """
    head = text.lstrip()[:4000]
    if ('"ooTextFile' in head[:300] or 'Object class = "TextGrid"' in head[:300]
            or head.startswith("ooBinaryFile")):
        return "textgrid"
    if head.startswith("EST_File utterance"):
        return "est-utt"
    lines = text.split("\n")
    if xlabel.header_end(lines) is not None:
        return "festival-segs"
    data = [ln for ln in lines[:400] if ln.strip() and not ln.lstrip().startswith(";")]
    if not data:
        return "pho" if any(ln.lstrip().startswith(";") for ln in lines) else None
    htk_hits = sum(bool(_HTK_LINE.match(ln)) for ln in data)
    pho_hits = sum(bool(_PHO_LINE.match(ln)) or ln.strip() == "#" for ln in data)
    ext = Path(str(path)).suffix.lower() if path is not None else ""
    hinted = _EXTENSIONS.get(ext)
    if htk_hits == pho_hits == 0:
        return hinted
    if htk_hits > pho_hits:
        return "htk"
    if pho_hits > htk_hits:
        return "pho"
    return hinted if hinted in ("htk", "pho") else "pho"


def resolve_format(fmt: str | None) -> str | None:
    """Normalise a user's format name (``None`` stays ``None``: sniff)."""
    if fmt is None or fmt == "auto":
        return None
    name = ALIASES.get(fmt.lower(), fmt.lower())
    if name not in _READERS:
        raise UsageError(f"unknown format {fmt!r}; available: {', '.join(FORMATS)}")
    return name


def parse_text(text: Text, fmt: str | None = None, *, tier: str | None = None,
               path: str | os.PathLike[str] | None = None) -> Utterance:
    """Read already decoded text with the reader of ``fmt`` (sniffed when ``None``).

    Unlike :func:`read_text` this does not turn unexpected exceptions into
    :class:`InputError`; the property tests use it to find reader bugs.
    """
    name = resolve_format(fmt)
    if name is None:
        name = sniff(text.text, path if path is not None else text.source)
        if name is None:
            raise InputError("cannot tell the format of this file (not a TextGrid, xlabel, "
                             "EST utterance, MBROLA .pho or HTK label file); give --format",
                             file=text.source)
    if tier is not None and name != "textgrid":
        raise UsageError(f"--tier applies to TextGrids only, and {text.source} is {name}")
    return _READERS[name].parse(text, tier=tier)


def read_text(text: Text, fmt: str | None = None, *, tier: str | None = None,
              path: str | os.PathLike[str] | None = None) -> Utterance:
    """Read already decoded text (see :func:`read`)."""
    try:
        return parse_text(text, fmt, tier=tier, path=path)
    except FestvisError:
        raise
    except (ValueError, IndexError, KeyError, OverflowError, RecursionError) as exc:
        # A reader bug on strange input must still come out as one line naming the file.
        raise InputError(f"cannot read this file: {type(exc).__name__}: {str(exc)[:100]}",
                         file=text.source) from exc


def read(path: str | os.PathLike[str], fmt: str | None = None, *,
         tier: str | None = None) -> Utterance:
    """Read a phone segmentation.

    Parameters
    ----------
    path
        A file, or ``"-"`` for standard input.
    fmt
        One of :data:`FORMATS` (or an alias such as ``"xlabel"``); ``None`` sniffs
        it from the content.
    tier
        TextGrids: the name of the phone tier (default: chosen by name).

    Returns
    -------
    Utterance
        Contiguous segments with times in seconds, labels as written (``phone``
        still ``None``), ``format`` and ``source`` set, and ``audio`` when a sound
        file of the same name lies beside the input (:func:`find_audio`).

    Raises
    ------
    InputError
        For a missing, empty, binary or malformed file (with file and line).
    UsageError
        For an unknown format name, or ``tier`` with a format that has no tiers.
    """
    source = "-" if str(path) == "-" else str(path)
    data = read_input_bytes(path)
    text = decode(data, "<stdin>" if source == "-" else source)
    utt = read_text(text, fmt, tier=tier, path=None if source == "-" else source)
    if text.encoding not in ("utf-8",):
        utt.notes.insert(0, f"decoded as {text.encoding}")
    utt.source = source
    if source != "-" and utt.audio is None:
        # no note here: reading uses no audio; the commands that do say which they use
        utt.audio = find_audio(Path(source))
    return utt


#: Sound-file extensions looked for beside an input, in order.
AUDIO_SUFFIXES = (".wav", ".WAV", ".flac", ".ogg", ".mp3")


def find_audio(path: Path) -> Path | None:
    """The recording that belongs to a segmentation: same name, a sound extension.

    ``K67MR003.TextGrid`` -> ``K67MR003.wav`` (WebMAUS, MFA and Praat keep them
    side by side). Returns ``None`` if there is none.
    """
    for suffix in AUDIO_SUFFIXES:
        candidate = path.with_suffix(suffix)
        if candidate != path and candidate.is_file():
            return candidate
    return None


__all__ = ["FORMATS", "parse_text", "read", "read_text", "sniff"]
