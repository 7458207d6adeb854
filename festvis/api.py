"""The library's front door, re-exported flat by :mod:`festvis` (``festvis.read`` ...).

Each function is one step of the pipeline, over plain data::

    utt = festvis.read("guten_tag.pho")            # file -> Utterance (German SAMPA)
    curves = festvis.curves(utt)                    # -> alpha(t) at the frame rate
    festvis.render(curves, "guten_tag.mp4")         # -> MP4 (with audio if given)

The command line, the batch runner, compare and fit call these functions; they import
heavy libraries (OpenGL, ffmpeg) only when they need them.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING

from .options import ReadOptions

if TYPE_CHECKING:  # pragma: no cover
    from .segments import Utterance


def read(source: str | os.PathLike[str], *, format: str | None = None,
         tier: str | None = None, phoneset: str | None = None, unknown: str = "error",
         options: ReadOptions | None = None) -> Utterance:
    """Read a phone segmentation and map its phones onto German SAMPA.

    Parameters
    ----------
    source
        A TextGrid, MBROLA ``.pho``, Festival ``.utt``/label file or HTK ``.lab``;
        ``"-"`` reads standard input. The format is sniffed from the content.
    format, tier, phoneset, unknown
        See :class:`festvis.options.ReadOptions`; or give ``options``.

    Returns
    -------
    Utterance
        Every segment has ``phone`` set; ``format``, ``phoneset`` and ``notes`` say
        what was read and how; ``audio`` is a recording found beside the input.

    Examples
    --------
    >>> import festvis
    >>> utt = festvis.read(festvis_test_data / "guten_tag_paper.pho")
    >>> utt.format, [s.phone for s in utt.segments][:5]
    ('pho', ['_', 'g', 'u:', 't', '@'])
    """
    from .phonesets import canonicalize, load_phoneset
    from .readers import read as read_raw

    opts = options or ReadOptions(format=format, tier=tier, phoneset=phoneset, unknown=unknown)
    if opts.phoneset is not None:
        load_phoneset(opts.phoneset)  # a wrong name fails before the file is read
    utt = read_raw(source, opts.format, tier=opts.tier)
    return canonicalize(utt, opts.phoneset, unknown=opts.unknown)
