"""The library's front door, re-exported flat by :mod:`festvis` (``festvis.read`` ...).

Each function is one step of the pipeline, over plain data::

    utt = festvis.read("guten_tag.pho")            # file -> Utterance (German SAMPA)
    curves = festvis.compute_curves(utt)            # -> alpha(t) at the frame rate
    festvis.write_video(curves, "guten_tag.mp4")    # -> MP4 (with audio if given)

The command line, the batch runner, compare and fit call these functions; they import
heavy libraries (OpenGL, ffmpeg) only when they need them.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .options import ReadOptions

if TYPE_CHECKING:  # pragma: no cover
    from .coarticulation import CoarticulationModel
    from .curves import Curves
    from .model import ArticulatoryModel
    from .render import EncoderSettings, RenderOptions, RenderResult
    from .segments import Utterance
    from .visemes import VisemeMap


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


def read_text(text: str, *, format: str | None = None,
              tier: str | None = None, phoneset: str | None = None,
              unknown: str = "error", source: str = "<text>") -> Utterance:
    """Read a phone segmentation given as text (the content of a file), like :func:`read`.

    Examples
    --------
    >>> import festvis
    >>> utt = festvis.read_text("_ 100\\na: 200\\n_ 100\\n", format="pho")
    >>> [(s.phone, round(s.end, 2)) for s in utt.segments]
    [('_', 0.1), ('a:', 0.3), ('_', 0.4)]
    """
    from .phonesets import canonicalize, load_phoneset
    from .readers import read_text as read_decoded
    from .readers._text import Text

    opts = ReadOptions(format=format, tier=tier, phoneset=phoneset, unknown=unknown)
    if opts.phoneset is not None:
        load_phoneset(opts.phoneset)
    utt = read_decoded(Text(text.replace("\r\n", "\n"), "utf-8", source), opts.format,
                       tier=opts.tier)
    return canonicalize(utt, opts.phoneset, unknown=opts.unknown)


def load_head(path: str | os.PathLike[str] | None = None) -> ArticulatoryModel:
    """Load a head model file (``.npz`` from ``build-model`` or ``individualize``).

    ``None`` gives the bundled generic head (synthetic; see the README).

    Examples
    --------
    >>> import festvis
    >>> head = festvis.load_head()
    >>> head.alpha_of("a:").shape
    (6,)
    """
    from .model import load_model

    return load_model(path)


def load_coarticulation(name: str = "cohen-massaro", **params: Any) -> CoarticulationModel:
    """A coarticulation model by registry name (``spline``, ``cohen-massaro`` ...).

    Examples
    --------
    >>> import festvis
    >>> festvis.load_coarticulation("spline").name
    'spline'
    """
    from .coarticulation import get_model

    return get_model(name, **params)


def compute_curves(utt: Utterance, *,
                   head: ArticulatoryModel | str | os.PathLike[str] | None = None,
                   coarticulation: str | CoarticulationModel = "cohen-massaro",
                   viseme_map: str | os.PathLike[str] | VisemeMap = "default", fps: float = 25.0,
                   params: Mapping[str, Any] | None = None) -> Curves:
    """The six articulatory parameters of ``utt`` at every video frame.

    Parameters
    ----------
    utt
        A read utterance (:func:`read`, :func:`read_text`, :func:`synthesize`).
    head
        A head model, its file, or ``None`` for the bundled generic head.
    coarticulation, params
        The coarticulation model (a registry name or a model) and its settings.
    viseme_map
        A viseme map name (``default``, ``paper``) or ``.toml`` file.
    fps
        Frame rate in frames/s; the curves have a row at every ``k / fps``.

    Examples
    --------
    >>> import festvis
    >>> c = festvis.compute_curves(festvis.read(festvis_test_data / "lampe.pho"), fps=25)
    >>> c.alpha.shape[1], c.fps
    (6, 25.0)
    """
    from .curves import compute_curves as compute

    model = head if head is None or hasattr(head, "alpha_of") else load_head(head)
    return compute(utt, model, viseme_map=viseme_map, coarticulation=coarticulation,
                          fps=fps, params=params)


def write_video(curves: Curves, output: str | os.PathLike[str], *,
                audio: str | os.PathLike[str] | None = None,
                head: ArticulatoryModel | None = None, options: RenderOptions | None = None,
                encoder: EncoderSettings | None = None, quiet: bool = True,
                start: float = 0.0, end: float | None = None) -> RenderResult:
    """Render curves to a video (``.mp4`` ...), a ``.gif`` or a directory of PNG frames.

    Parameters
    ----------
    curves
        From :func:`compute_curves` (its head model is used).
    output
        Target path; the kind follows the suffix (a path ending in ``/`` for PNGs).
    audio
        The soundtrack (a WAV, or anything ffmpeg reads), e.g. ``utt.audio``; ``None``
        writes a silent video. The video lasts as long as the longer of sound and
        segments.
    head
        The head model to show (default: the one the curves were computed with).
    options, encoder
        The look of the frames (:class:`festvis.render.RenderOptions`: view, size ...)
        and the H.264 settings.
    start, end
        Write only the frames showing ``start`` .. ``end`` seconds (and that part of the
        sound), as ffmpeg's ``-ss``/``-to``.
    """
    from .render import render_animation

    model = head if head is not None else curves.model
    if model is None:
        model = load_head()
    return render_animation(model, curves.channels(model), curves.fps, output,
                            segments_end=curves.utterance.end, audio=audio, options=options,
                            encoder=encoder, quiet=quiet, start=start, end=end)


def synthesize(text: str, *, voice: str = "de", wav_out: str | os.PathLike[str] | None = None,
               tts: str = "espeak") -> Utterance:
    """Say German ``text`` with a TTS; return the utterance with ``audio`` set to the speech.

    Parameters
    ----------
    text
        What to say.
    voice
        The voice: an espeak-ng voice (``de``, ``de+f3``) or, with ``tts="festival"``, a
        Festival voice name.
    wav_out
        Where to write the speech (default: a temporary file).
    tts
        ``"espeak"`` (built in) or ``"festival"`` (a Festival installation).
    """
    from .phonesets import canonicalize

    if tts == "espeak":
        from .tts import espeak

        utt, _ = espeak.synthesize(text, voice, wav_out=wav_out)
        return canonicalize(utt)
    if tts == "festival":
        import tempfile

        from .tts import festival

        workdir = tempfile.mkdtemp(prefix="festvis-festival-")
        run = festival.run_festival(text, workdir, voice=None if voice == "de" else voice)
        from .resources import available

        known = run.phoneset if run.phoneset in available("lexicon") else None
        utt = canonicalize(run.utterance, known)
        if wav_out is not None:
            import shutil

            shutil.copyfile(run.wave, wav_out)
            utt.audio = Path(wav_out)
        return utt
    from .errors import UsageError

    raise UsageError(f"tts={tts!r}: expected espeak or festival")
