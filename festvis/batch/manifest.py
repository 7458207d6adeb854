"""Reading a batch manifest: one row per stimulus, in CSV or JSON Lines.

The CSV reader takes what spreadsheets write: a UTF-8 byte-order mark, Excel's
Windows-1252 or UTF-16 exports, quoted cells with commas and line breaks, CRLF line
ends, ``;`` or tab as the delimiter (sniffed from the header), trailing empty cells
and empty rows. Column names are matched loosely (``"Head model"``, ``"SNR (dB)"``
and ``"snr_db"`` all work). Columns festvis does not know are carried through to
the results manifest unchanged, unless the name is close to a known one, which is
almost always a typo and is refused.

This module only reads and normalises; :mod:`festvis.batch.config` checks the
values and resolves them into item configurations.
"""

from __future__ import annotations

import csv
import difflib
import hashlib
import io
import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..fileio import read_input_bytes

#: The manifest columns and what they mean (the README table is made from this).
COLUMNS: dict[str, str] = {
    "id": "Name of the stimulus; the outputs are OUTDIR/ID.mp4 and OUTDIR/ID.wav. Letters, "
          "digits, '-', '_', '.', and '/' for sub-folders; nothing that leaves OUTDIR.",
    "input": "German text for the TTS, or a file: a segmentation (.lab, .TextGrid, .pho, .utt, "
             "...) or a .txt file of text. Paths are relative to the manifest. Prefix "
             "'text:' or 'file:' to force one reading.",
    "audio": "Recording that belongs to a segmentation input (WAV). Default: the audio the "
             "segmentation names, if any.",
    "head": "Head model file (.npz from festvis build-model/individualize). Default: the "
             "bundled generic head.",
    "coarticulation": "Coarticulation model name (default cohen-massaro).",
    "viseme_map": "Viseme map name or .toml file (default 'default').",
    "view": "Camera view: front, profile, three-quarter (default front).",
    "size": "Frame size WIDTHxHEIGHT in pixels, both even (default 640x480).",
    "fps": "Frames per second (default 25).",
    "condition": "av (face and sound), v (silent video), a (sound with a still face at "
                 "rest). Default av.",
    "noise": "none, white, speech-shaped (from the item's own long-term spectrum), or a "
             "noise WAV file. Default none.",
    "snr_db": "Signal-to-noise ratio in dB over the whole clip (speech RMS / noise RMS); "
              "required with noise, -60 to 60.",
    "audio_from": "Id of another row whose (clean) audio goes on this row's video: "
                  "incongruent pairs. Condition av only.",
    "seed": "Integer seed for the noise (default: derived from the id).",
    "tts": "espeak (built-in, default) or festival, or festival:VOICE, for text inputs; "
           "mbrola:VOICE (a voice name such as de1, or a voice file's path) voices a .pho "
           "input with MBROLA, as render --mbrola does.",
}

#: Other spellings of column names (after normalisation).
ALIASES: dict[str, str] = {
    "head_model": "head",
    "coarticulation_model": "coarticulation",
    "coart": "coarticulation",
    "map": "viseme_map",
    "visemes": "viseme_map",
    "snr": "snr_db",
    "snr_in_db": "snr_db",
    "frame_rate": "fps",
    "audio_source": "audio_from",
    "voice": "tts",
    "cond": "condition",
}

#: Old column names: a manifest that uses one gets an error naming the new one.
RENAMED: dict[str, str] = {
    "model": "head",
}

REQUIRED = ("id", "input")


@dataclass
class ManifestRow:
    """One stimulus row as written, before its values are checked.

    Attributes
    ----------
    line
        1-based line of the manifest where the row starts.
    values
        Canonical column name -> cell value (``str`` from CSV; any JSON value from
        JSON Lines). Empty cells are left out.
    extra
        Columns festvis does not use, passed through to the results.
    error
        A problem with the row's shape (too many cells, not a JSON object), if any.
    """

    line: int
    values: dict[str, Any] = field(default_factory=dict)
    extra: dict[str, str] = field(default_factory=dict)
    error: str | None = None

    @property
    def id(self) -> str:
        """The row's id as written (``""`` if missing)."""
        value = self.values.get("id")
        return "" if value is None else str(value).strip()


@dataclass
class Manifest:
    """A whole manifest.

    Attributes
    ----------
    path
        The manifest file (``-`` for standard input).
    format
        ``"csv"`` or ``"jsonl"``.
    rows
        The rows in file order (empty and comment rows dropped).
    columns
        Canonical names of the festvis columns present.
    extra_columns
        Names of the passed-through columns, in file order.
    notes
        Things the user should know (encoding fallback, ...).
    sha256
        SHA-256 (hex) of the manifest's bytes.
    """

    path: Path
    format: str
    rows: list[ManifestRow]
    columns: list[str]
    extra_columns: list[str]
    notes: list[str] = field(default_factory=list)
    sha256: str = ""

    @property
    def base_dir(self) -> Path:
        """Directory relative paths in the manifest are resolved against."""
        return self.path.resolve().parent


def normalize_column(name: str) -> str:
    """Canonical spelling of a column header: lower case, ``_`` between words.

    ``"Head model"`` -> ``"head_model"``, ``"SNR (dB)"`` -> ``"snr_db"``.
    """
    key = re.sub(r"[^0-9a-z]+", "_", name.strip().lower()).strip("_")
    return ALIASES.get(key, key)


def _check_columns(headers: list[str], path: Path, line: int,
                   required: tuple[str, ...] = REQUIRED) -> tuple[list[str | None], list[str]]:
    """Map each header to a canonical column or ``None`` (extra); refuse typos and repeats."""
    mapped: list[str | None] = []
    extra: list[str] = []
    seen: dict[str, str] = {}
    for header in headers:
        if not header.strip():
            mapped.append(None)
            continue
        key = normalize_column(header)
        if key in RENAMED:
            raise InputError(f"column {header!r} is now {RENAMED[key]!r}", file=path, line=line)
        if key in COLUMNS:
            if key in seen:
                raise InputError(f"column {header!r} repeats column {seen[key]!r}",
                                 file=path, line=line)
            seen[key] = header
            mapped.append(key)
            continue
        close = difflib.get_close_matches(key, list(COLUMNS) + list(ALIASES), n=1, cutoff=0.8)
        if close:
            raise InputError(f"unknown column {header!r} (did you mean "
                             f"{ALIASES.get(close[0], close[0])!r}?)", file=path, line=line)
        mapped.append(None)
        extra.append(header.strip())
    missing = [c for c in required if c not in seen]
    if missing:
        raise InputError(f"the manifest needs the column(s) {', '.join(missing)}; found "
                         f"{', '.join(repr(h) for h in headers)}", file=path, line=line)
    return mapped, extra


def _decode(raw: bytes, path: Path) -> tuple[str, list[str]]:
    """Decode manifest bytes as spreadsheets write them; return text and notes."""
    if raw.startswith((b"\xff\xfe", b"\xfe\xff")):
        try:
            return raw.decode("utf-16"), []
        except UnicodeDecodeError as exc:
            raise InputError(f"invalid UTF-16: {exc.reason}", file=path) from None
    try:
        return raw.decode("utf-8-sig"), []
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        try:
            text = raw.decode("cp1252")
        except UnicodeDecodeError:
            raise InputError("not UTF-8 text (save the sheet as 'CSV UTF-8')",
                             file=path, line=line) from None
        return text, [f"{path}: not UTF-8 (first at line {line}); read as Windows-1252"]


def _sniff_delimiter(text: str) -> str:
    """The delimiter of the header line: the most frequent of ``, ; TAB`` (default ``,``)."""
    for line in text.splitlines():
        if line.strip() and not line.lstrip().startswith("#"):
            unquoted = re.sub(r'"[^"]*"', "", line)
            counts = {d: unquoted.count(d) for d in (",", ";", "\t")}
            best = max(counts, key=lambda d: counts[d])
            return best if counts[best] else ","
    return ","


def _read_csv(text: str, path: Path) -> tuple[list[ManifestRow], list[str], list[str]]:
    reader = csv.reader(io.StringIO(text, newline=""), delimiter=_sniff_delimiter(text),
                        strict=True)
    mapped: list[str | None] | None = None
    extra_columns: list[str] = []
    headers: list[str] = []
    rows: list[ManifestRow] = []
    end_of_previous = 0
    try:
        for cells in reader:
            line = end_of_previous + 1
            end_of_previous = reader.line_num
            if not any(c.strip() for c in cells) or cells[0].lstrip().startswith("#"):
                continue
            if mapped is None:
                headers = cells
                mapped, extra_columns = _check_columns(cells, path, line)
                continue
            row = ManifestRow(line=line)
            if len(cells) > len(mapped) and any(c.strip() for c in cells[len(mapped):]):
                row.error = (f"{len(cells)} cells but the header has {len(mapped)} columns "
                             "(an unquoted delimiter in a cell?)")
            for key, header, cell in zip(mapped, headers, cells, strict=False):
                value = cell.strip()
                if key is None:
                    if header.strip():
                        row.extra[header.strip()] = value
                elif value:
                    row.values[key] = value
            for header in headers[len(cells):]:
                if header.strip() and normalize_column(header) not in COLUMNS:
                    row.extra[header.strip()] = ""
            rows.append(row)
    except csv.Error as exc:
        raise InputError(f"malformed CSV: {exc}", file=path, line=reader.line_num) from None
    if mapped is None:
        raise InputError("the manifest is empty (expected a header row with id, input, ...)",
                         file=path)
    columns = [k for k in mapped if k is not None]
    return rows, columns, extra_columns


def _read_jsonl(text: str, path: Path) -> tuple[list[ManifestRow], list[str], list[str]]:
    rows: list[ManifestRow] = []
    columns: list[str] = []
    extra_columns: list[str] = []
    for number, line_text in enumerate(text.splitlines(), start=1):
        stripped = line_text.strip()
        if not stripped or stripped.startswith("#"):
            continue
        try:
            obj = json.loads(stripped)
        except json.JSONDecodeError as exc:
            raise InputError(f"invalid JSON: {exc.msg} (column {exc.colno})",
                             file=path, line=number) from None
        except RecursionError:
            raise InputError("invalid JSON: nested too deeply", file=path, line=number) from None
        row = ManifestRow(line=number)
        if not isinstance(obj, dict):
            row.error = f"expected a JSON object per line, got {type(obj).__name__}"
            rows.append(row)
            continue
        mapped, _ = _check_columns(list(obj), path, number, required=())
        for key, (header, value) in zip(mapped, obj.items(), strict=True):
            if isinstance(value, (list, dict)) and not (key == "size" and isinstance(value, list)):
                # only size takes a list ([W, H]); any other list or object would
                # be used as its Python text ("['a']")
                row.error = (f"column {header.strip()!r} holds a JSON "
                             f"{'list' if isinstance(value, list) else 'object'}; a cell must "
                             "be a string, a number, true/false or null")
                break
            if key is None:
                row.extra[header.strip()] = "" if value is None else str(value)
                if header.strip() not in extra_columns:
                    extra_columns.append(header.strip())
            elif value is not None and not (isinstance(value, str) and not value.strip()):
                row.values[key] = value.strip() if isinstance(value, str) else value
                if key not in columns:
                    columns.append(key)
        rows.append(row)
    if not rows:
        raise InputError("the manifest has no rows", file=path)
    return rows, columns, extra_columns


def read_manifest(path: str | Path) -> Manifest:
    """Read a batch manifest (CSV or JSON Lines).

    The format follows the extension (``.jsonl``, ``.ndjson``, ``.json`` are JSON
    Lines; anything else is sniffed: a first non-blank character ``{`` means JSON
    Lines, otherwise CSV).

    Parameters
    ----------
    path
        The manifest file.

    Returns
    -------
    Manifest
        Its rows with canonical column names; values are not yet checked.

    Raises
    ------
    InputError
        If the file cannot be read or decoded, is not CSV/JSON Lines, lacks the
        ``id`` or ``input`` column, or names a column that looks like a typo. Problems
        confined to one row are kept in :attr:`ManifestRow.error` instead, so that the
        other rows can go on.
    """
    path = Path(path)
    raw = read_input_bytes(path, "manifest")
    text, notes = _decode(raw, path)
    suffix = path.suffix.lower()
    if suffix in (".jsonl", ".ndjson", ".json") or (
        suffix != ".csv" and text.lstrip().startswith("{")
    ):
        rows, columns, extra = _read_jsonl(text, path)
        fmt = "jsonl"
    else:
        rows, columns, extra = _read_csv(text, path)
        fmt = "csv"
    return Manifest(path=path, format=fmt, rows=rows, columns=columns, extra_columns=extra,
                    notes=notes, sha256=hashlib.sha256(raw).hexdigest())
