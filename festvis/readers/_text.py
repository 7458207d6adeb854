"""Turning input bytes into text: encodings, byte-order marks, binary files.

Readers work on ``str``. This module decides how the bytes are encoded (UTF-8,
UTF-16 with or without a byte-order mark, ISO-8859-1 as a fallback for old
MBROLA and xlabel files) and refuses data that is not text.
"""

from __future__ import annotations

import codecs
import re
from dataclasses import dataclass

from ..errors import InputError

PRAAT_BINARY_MAGIC = b"ooBinaryFile"


@dataclass(frozen=True)
class Text:
    """Decoded input.

    Attributes
    ----------
    text
        The content with line ends normalised to ``"\\n"`` and no BOM.
    encoding
        The encoding it was decoded from (``"utf-8"``, ``"utf-16-be"``, ...).
    source
        The file name for messages (``"-"`` for standard input).
    """

    text: str
    encoding: str
    source: str

    def lines(self) -> list[str]:
        """The lines of the text (1-based line k is ``lines()[k - 1]``)."""
        return self.text.split("\n")


def _utf16_without_bom(data: bytes) -> str | None:
    """Return ``"utf-16-le"``/``"-be"`` when the bytes look like BOM-less UTF-16 ASCII text."""
    if len(data) < 4 or len(data) % 2:
        return None
    even, odd = data[0::2], data[1::2]
    if odd.count(0) > 0.9 * len(odd) and even.count(0) < 0.1 * len(even):
        return "utf-16-le"
    if even.count(0) > 0.9 * len(even) and odd.count(0) < 0.1 * len(odd):
        return "utf-16-be"
    return None


def decode(data: bytes, source: str) -> Text:
    """Decode the bytes of an input file.

    Raises
    ------
    InputError
        If the file is empty, is a Praat binary file, or is not text.
    """
    if data.startswith(PRAAT_BINARY_MAGIC):
        raise InputError("this is a Praat binary file; open it in Praat and save it as a "
                         "text file (Save as text file...) to read it", file=source)
    if not data.strip():
        raise InputError("the file is empty", file=source)
    encoding = None
    if data.startswith(codecs.BOM_UTF8):
        encoding, data = "utf-8", data[len(codecs.BOM_UTF8):]
    elif data.startswith(codecs.BOM_UTF16_BE):
        encoding, data = "utf-16-be", data[2:]
    elif data.startswith(codecs.BOM_UTF16_LE):
        encoding, data = "utf-16-le", data[2:]
    else:
        encoding = _utf16_without_bom(data)
    if encoding is not None:
        try:
            text = data.decode(encoding)
        except UnicodeDecodeError as exc:
            raise InputError(f"not valid {encoding.upper()} text (byte {exc.start})",
                             file=source) from None
    else:
        try:
            text, encoding = data.decode("utf-8"), "utf-8"
        except UnicodeDecodeError as exc:
            _refuse_mixed_utf8(data, exc, source)
            text, encoding = data.decode("latin-1"), "iso-8859-1"
    if text.startswith(PRAAT_BINARY_MAGIC.decode()):
        raise InputError("this is a Praat binary file; open it in Praat and save it as a "
                         "text file (Save as text file...) to read it", file=source)
    _refuse_binary(text, source)
    text = text.replace("\r\n", "\n").replace("\r", "\n")
    if not text.strip():
        raise InputError("the file is empty", file=source)
    return Text(text=text, encoding=encoding, source=source)


#: A well-formed UTF-8 sequence of a character beyond ASCII.
_UTF8_MULTIBYTE = re.compile(rb"[\xc2-\xdf][\x80-\xbf]|[\xe0-\xef][\x80-\xbf]{2}"
                             rb"|[\xf0-\xf4][\x80-\xbf]{3}")


def _refuse_mixed_utf8(data: bytes, exc: UnicodeDecodeError, source: str) -> None:
    """Stop at a bad byte in a file that is otherwise UTF-8 (Latin-1 would garble it all).

    A file without any UTF-8 sequence beyond ASCII is Latin-1 (Festival's German
    voices write it) and is read as such; one that has them is UTF-8 with a damaged
    byte, reported with its line and column.
    """
    if not _UTF8_MULTIBYTE.search(data):
        return
    line = data.count(b"\n", 0, exc.start) + 1
    column = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
    raise InputError(f"not valid UTF-8: byte 0x{data[exc.start]:02x} at column {column} "
                     f"(byte {exc.start} of the file), in a file that is otherwise UTF-8; "
                     "fix that byte or save the file as UTF-8", file=source, line=line)


_ALLOWED_CONTROL = {"\t", "\n", "\r", "\f", "\v", "\x1a"}


def _refuse_binary(text: str, source: str) -> None:
    """Raise InputError for text with NUL bytes or many control characters."""
    if "\x00" in text:
        line = text.count("\n", 0, text.index("\x00")) + 1
        raise InputError("this is not a text file (it contains NUL bytes)", file=source,
                         line=line)
    sample = text[:65536]
    control = sum(1 for c in sample if (c < " " and c not in _ALLOWED_CONTROL)
                  or "\x7f" <= c <= "\x9f")
    if control > max(8, len(sample) // 100):
        raise InputError("this is not a text file (it contains binary data)", file=source)
