"""Running Festival as a subprocess and collecting what its festvis plugin saved.

Festival is driven with the shipped plugin (``festvis/assets/festvis.scm``) and a
fixed driver script (``festvis_run.scm``). Nothing the user supplies is ever put
into Scheme or a shell line: the text goes to Festival in a file that its own
tokenizer reads (as with ``festival --tts FILE``), and file names and the voice
name travel in environment variables. Festival reads 8-bit text; the text is
written twice, as ISO-8859-1 for voices that read it (IMS German) and
transliterated to ASCII for English voices (which would spell out each letter of
a word with an umlaut); the driver picks the one for the voice's language.

The plugin writes each utterance Festival synthesizes as ``uttNNNN.segs``,
``uttNNNN.utt`` and ``uttNNNN.wav``; :func:`collect` joins them into one
:class:`~festvis.segments.Utterance` on the time axis of the joined wave.
"""

from __future__ import annotations

import math
import os
import re
import subprocess
import unicodedata
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

from ..errors import InputError, ToolError, UsageError
from ..resources import asset_path
from ..segments import Segment, Utterance, Word
from ..wav import join_waves, wave_seconds
from . import find_program

#: Name pattern a voice must have (Festival voices are ``voice_NAME`` functions).
VOICE_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.+-]*")
#: Silence labels of Festival's English phone sets and of MBROLA (IMS German).
SILENCES = ("pau", "h#", "brth", "sil", "_")
#: Default prefix of the plugin's numbered files.
PREFIX = "utt"

_INSTALL_HINT = (
    "install Festival and a voice (Debian/Ubuntu: apt-get install festival festvox-kallpc16k), "
    "or name the program with --festival PATH"
)

# Typographic characters that Festival's tokenizers do not know, as the ASCII
# they stand for. Applied before encoding for either Latin-1 or ASCII.
_PUNCTUATION = {
    "\u2018": "'", "\u2019": "'", "\u201a": "'", "\u201b": "'", "\u2032": "'",
    "\u201c": '"', "\u201d": '"', "\u201e": '"', "\u201f": '"', "\u2033": '"',
    "\u2039": "'", "\u203a": "'",
    "\u2010": "-", "\u2011": "-", "\u2012": "-", "\u2013": "-", "\u2014": " - ",
    "\u2015": " - ", "\u2212": "-",
    "\u2026": "...", "\u2022": "*", "\u00a0": " ", "\u2009": " ", "\u200a": " ",
    "\u202f": " ", "\u2007": " ", "\u200b": "", "\ufeff": "", "\u20ac": " EUR ",
}
# Letters that do not decompose into an ASCII base letter plus accents.
_ASCII_LETTERS = {
    "ß": "ss", "ẞ": "SS", "æ": "ae", "Æ": "AE", "œ": "oe", "Œ": "OE", "ø": "o", "Ø": "O",
    "ð": "d", "Ð": "D", "þ": "th", "Þ": "Th", "ł": "l", "Ł": "L", "đ": "d", "Đ": "D",
    "ı": "i", "«": '"', "»": '"', "¡": "!", "¿": "?", "°": " degrees ", "×": "x",
}


@dataclass(frozen=True)
class FestivalText:
    """The text as Festival gets it.

    Attributes
    ----------
    latin1, ascii
        The text encoded as ISO-8859-1 and as ASCII.
    replaced_latin1, replaced_ascii
        The characters (distinct, in order of appearance) that had no equivalent
        in that encoding and were replaced by a space.
    """

    latin1: bytes
    ascii: bytes
    replaced_latin1: tuple[str, ...] = ()
    replaced_ascii: tuple[str, ...] = ()


@dataclass
class FestivalRun:
    """What one run of Festival produced.

    Attributes
    ----------
    utterance
        The segments of all utterances Festival made of the text, joined on the
        time axis of :attr:`wave` (raw Festival phone labels; ``audio`` is set).
    wave
        The joined wave of all utterances.
    parts
        Base paths (without suffix) of the per-utterance files in the work directory.
    voice, language, phoneset
        What Festival used (``phoneset`` is Festival's name, e.g. ``"radio"``).
    text_encoding
        ``"latin-1"`` or ``"ascii"``: which version of the text Festival read.
    notes
        Things the user should know (replaced characters ...).
    stderr
        What Festival printed on standard error.
    """

    utterance: Utterance
    wave: Path
    parts: tuple[Path, ...]
    voice: str
    language: str
    phoneset: str
    text_encoding: str
    notes: list[str] = field(default_factory=list)
    stderr: str = ""


def plugin_path() -> Path:
    """Return the path of the shipped Festival plugin ``festvis.scm``."""
    return asset_path("festvis.scm")


def festival_program(program: str | os.PathLike[str] | None = None) -> str:
    """Return the Festival executable to run.

    Parameters
    ----------
    program
        A program name or path; ``None`` means ``festival`` on ``PATH``.

    Raises
    ------
    ToolError
        If it cannot be found; the message says what to install.
    """
    return find_program(program, "festival", "Festival", _INSTALL_HINT)


def scheme_string(text: str) -> str:
    """Return ``text`` as a Scheme (SIOD) string literal, quotes and backslashes escaped.

    Used only for configuration snippets shown to the user (file names); user
    text never becomes Scheme.
    """
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _clean(text: str) -> str:
    # NFC, typographic punctuation to ASCII, control characters (not newline/tab) to spaces.
    text = unicodedata.normalize("NFC", text).replace("\r\n", "\n").replace("\r", "\n")
    out = []
    for ch in text:
        ch = _PUNCTUATION.get(ch, ch)
        if len(ch) == 1 and ch not in "\n\t" and unicodedata.category(ch) in ("Cc", "Cf"):
            ch = " "
        out.append(ch)
    return "".join(out)


def _transliterate(text: str, limit: int) -> tuple[str, tuple[str, ...]]:
    # Characters above code point `limit` to their base letters (é -> e), others to a space.
    out: list[str] = []
    replaced: dict[str, None] = {}
    for ch in text:
        if ord(ch) <= limit:
            out.append(ch)
            continue
        sub = _ASCII_LETTERS.get(ch)
        if sub is None:
            base = "".join(c for c in unicodedata.normalize("NFKD", ch)
                           if not unicodedata.combining(c))
            sub = base if base and all(ord(c) <= limit for c in base) else None
        if sub is None or (not sub.strip() and ch.strip()):
            replaced[ch] = None
            sub = " "
        out.append(sub)
    return "".join(out), tuple(replaced)


def festival_text(text: str) -> FestivalText:
    """Prepare ``text`` for Festival's 8-bit tokenizer.

    Parameters
    ----------
    text
        Any Unicode text. Quotes, backslashes, parentheses and newlines are kept
        as they are: they are text to Festival, never code.

    Returns
    -------
    FestivalText
        The Latin-1 and ASCII versions and what could not be represented.
    """
    clean = _clean(text)
    latin1, lost1 = _transliterate(clean, 0xFF)
    ascii_, lost2 = _transliterate(clean, 0x7F)
    return FestivalText(latin1.encode("latin-1"), ascii_.encode("ascii"), lost1, lost2)


def _read_info(path: Path) -> dict[str, str]:
    info: dict[str, str] = {}
    if path.is_file():
        for line in path.read_text(encoding="latin-1").splitlines():
            key, _, value = line.partition(" ")
            info[key] = value.strip()
    return info


def _tail(text: str, lines: int = 6) -> str:
    kept = [ln.strip() for ln in text.strip().splitlines() if ln.strip()]
    return " | ".join(kept[-lines:])


def check_timeout(timeout: float | None) -> None:
    """Refuse a Festival time limit that is not a positive number of seconds.

    Raises
    ------
    UsageError
        For zero, a negative number, NaN or infinity (``None``: no limit, fine).
    """
    if timeout is not None and not 0 < timeout < math.inf:
        raise UsageError(f"--timeout: Festival's time limit must be a positive number of "
                         f"seconds, not {timeout:g}")


def _excerpt(text: str, limit: int = 60) -> str:
    """The text quoted for a message, shortened to ``limit`` characters."""
    one = " ".join(text.split())
    return repr(one if len(one) <= limit else one[:limit - 3] + "...")


def crash_message(returncode: int, text: str, stderr_tail: str) -> str:
    """What to say when Festival was killed by a signal (``returncode`` is minus it)."""
    import signal

    try:
        name = signal.Signals(-returncode).name
    except ValueError:
        name = f"signal {-returncode}"
    said = f": {stderr_tail}" if stderr_tail else " (it wrote nothing on standard error)"
    return f"Festival crashed ({name}) on the text {_excerpt(text)}{said}"


def run_festival(
    text: str,
    workdir: str | os.PathLike[str],
    *,
    voice: str | None = None,
    program: str | os.PathLike[str] | None = None,
    timeout: float | None = None,
) -> FestivalRun:
    """Synthesize ``text`` with Festival and its festvis plugin; join the result.

    Parameters
    ----------
    text
        The text to speak (any Unicode; see :func:`festival_text`).
    workdir
        An existing directory for Festival's numbered files and the joined wave
        (``festival.wav``). Existing numbered files there are not overwritten:
        the plugin numbers on from the first free number, and only this run's
        files are joined.
    voice
        A Festival voice name without the ``voice_`` prefix (``"kal_diphone"``,
        ``"german_de2_os"``); ``None`` for Festival's default voice.
    program
        The Festival executable; default ``festival`` on ``PATH``.
    timeout
        Seconds to allow Festival, or ``None`` for no limit.

    Returns
    -------
    FestivalRun

    Raises
    ------
    UsageError
        For empty text, an unknown or malformed voice name, or a timeout that is
        not a positive number.
    ToolError
        If Festival is missing, fails, or saves no utterance.
    """
    check_timeout(timeout)
    festival = festival_program(program)
    if not text.strip():
        raise UsageError("no text to synthesize (the text is empty)")
    if voice is not None:
        voice = voice.removeprefix("voice_")
        if not VOICE_NAME.fullmatch(voice):
            raise UsageError(f"not a Festival voice name: {voice!r}")
    work = Path(workdir).resolve()
    prepared = festival_text(text)
    files = _write_text_files(work, prepared)
    before = {p.name for p in work.glob(f"{PREFIX}[0-9][0-9][0-9][0-9]*.wav")}
    stderr = _run_plugin(festival, work, files, voice, text, timeout)
    info = _read_info(files["info"])
    new = [p for p in numbered_parts_or_none(work) if p.with_suffix(".wav").name not in before]
    if not new:
        raise ToolError("Festival ran but no utterance was saved"
                        + (f": {_tail(stderr)}" if stderr.strip() else
                           " (the text has nothing Festival can say?)"))
    bases = tuple(new)
    silences = tuple(info.get("silences", "").split())
    joined_wave = work / "festival.wav"
    utt, notes = collect(bases, joined_wave, silences=silences or SILENCES)
    encoding = info.get("text", "latin-1")
    notes += _text_notes(prepared, encoding)
    utt.notes.extend(notes)
    return FestivalRun(
        utterance=utt, wave=joined_wave, parts=bases, voice=info.get("voice", voice or "?"),
        language=info.get("language", "unknown"), phoneset=info.get("phoneset", ""),
        text_encoding=encoding, notes=notes, stderr=stderr,
    )


def _write_text_files(work: Path, prepared: FestivalText) -> dict[str, Path]:
    """The text in Latin-1 and in ASCII for the plugin (it reads the one the voice
    takes), and where it writes what it used (the info file, removed first)."""
    files = {"latin1": work / "festvis-text.latin1.txt",
             "ascii": work / "festvis-text.ascii.txt",
             "info": work / "festvis-festival.info"}
    files["latin1"].write_bytes(prepared.latin1 + b"\n")
    files["ascii"].write_bytes(prepared.ascii + b"\n")
    files["info"].unlink(missing_ok=True)
    return files


def _run_plugin(festival: str, work: Path, files: dict[str, Path], voice: str | None,
                text: str, timeout: float | None) -> str:
    """Run Festival with the festvis plugin in ``work``; return its standard error.

    Raises
    ------
    UsageError
        For a voice Festival does not have.
    ToolError
        If Festival times out, cannot start, crashes, fails or cannot save.
    """
    env = dict(os.environ)
    env.update(
        FESTVIS_PLUGIN=str(plugin_path()),
        FESTVIS_OUT=str(work),
        FESTVIS_TEXT_LATIN1=str(files["latin1"]),
        FESTVIS_TEXT_ASCII=str(files["ascii"]),
        FESTVIS_INFO=str(files["info"]),
    )
    env.pop("FESTVIS_VOICE", None)
    if voice is not None:
        env["FESTVIS_VOICE"] = voice
    try:
        proc = subprocess.run(
            [festival, "-b", str(asset_path("festvis_run.scm"))],
            env=env, stdin=subprocess.DEVNULL, capture_output=True, timeout=timeout,
            cwd=work, check=False,
        )
    except subprocess.TimeoutExpired:
        raise ToolError(f"Festival did not finish within {timeout:g} s") from None
    except OSError as exc:
        raise ToolError(f"cannot run Festival ({festival}): {exc.strerror}") from None
    stderr = proc.stderr.decode("latin-1")
    if proc.returncode == 3 and "unknown voice" in stderr:
        raise UsageError(_tail(stderr, 1).replace("festvis-run: ", ""))
    if proc.returncode < 0:
        raise ToolError(crash_message(proc.returncode, text, _tail(stderr)))
    if proc.returncode != 0:
        said = _tail(stderr) or "(it wrote nothing on standard error)"
        raise ToolError(f"Festival failed (exit status {proc.returncode}) on the text "
                        f"{_excerpt(text)}: {said}")
    if "festvis.scm: could not save" in stderr or "festvis.scm: cannot create" in stderr:
        # An utterance whose files could not be written would be missing from the video.
        raise ToolError(f"Festival could not save every utterance in {work}: {_tail(stderr, 3)}")
    return stderr


def _text_notes(prepared: FestivalText, encoding: str) -> list[str]:
    """What the user should know about the text Festival read (replaced characters,
    transliteration for an English voice)."""
    notes = []
    lost = prepared.replaced_ascii if encoding == "ascii" else prepared.replaced_latin1
    if lost:
        notes.append(f"{len(lost)} character(s) that Festival cannot read were replaced by "
                     f"spaces: {''.join(lost)!r}")
    if encoding == "ascii" and any(ord(c) > 0x7F for c in prepared.latin1.decode("latin-1")):
        notes.append("the voice is English: accented letters were transliterated to ASCII "
                     "(Festival's English voices spell out letters they do not know)")
    return notes


def numbered_parts_or_none(directory: Path, prefix: str = PREFIX) -> tuple[Path, ...]:
    """Like :func:`numbered_parts`, but an empty tuple where there are none."""
    try:
        return numbered_parts(directory, prefix)
    except InputError:
        return ()


def numbered_parts(directory: str | os.PathLike[str], prefix: str = PREFIX) -> tuple[Path, ...]:
    """Return the base paths of the plugin's numbered files in ``directory``, in order.

    A part is a ``PREFIXNNNN.wav`` with a ``.utt`` or ``.segs`` beside it.

    Raises
    ------
    InputError
        If ``directory`` holds no such files.
    """
    d = Path(directory)
    if not d.is_dir():
        raise InputError("no such directory", file=d)
    pattern = re.compile(re.escape(prefix) + r"(\d+)\.wav")
    found = []
    for p in d.iterdir():
        m = pattern.fullmatch(p.name)
        if m and (p.with_suffix(".utt").is_file() or p.with_suffix(".segs").is_file()):
            found.append((int(m.group(1)), p.with_suffix("")))
    if not found:
        raise InputError(f"no {prefix}NNNN.wav with a .segs or .utt beside it "
                         "(written by festvis.scm)", file=d)
    return tuple(base for _, base in sorted(found))


@dataclass(frozen=True)
class RunParts:
    """The utterances one Festival session saved into a directory (its run file).

    Attributes
    ----------
    parts
        Base paths (``DIR/utt0003``) of this run's utterances, in order.
    voice, phoneset
        The voice and Festival phone set the session used (``""`` where unknown).
    left_out
        How many numbered utterances in the directory belong to other runs.
    from_run_file
        ``False`` where the directory has no run file (a plugin before version 2, or
        hand-made files): then ``parts`` are all the numbered files.
    """

    parts: tuple[Path, ...]
    voice: str
    phoneset: str
    left_out: int
    from_run_file: bool


def latest_run(directory: str | os.PathLike[str], prefix: str = PREFIX) -> RunParts:
    """The numbered files of the latest Festival session that wrote into ``directory``.

    festvis.scm rewrites ``DIR/PREFIX.run`` at the first utterance of each session
    (``voice NAME``, ``phoneset NAME``, then one base name per utterance), so earlier
    sessions' files in the same directory are not joined into this video.

    Raises
    ------
    InputError
        If ``directory`` holds no numbered files, or the run file names one that
        is missing.
    """
    everything = numbered_parts(directory, prefix)
    run_file = Path(directory) / f"{prefix}.run"
    if not run_file.is_file():
        return RunParts(everything, "", "", 0, False)
    fields: dict[str, str] = {}
    names: list[str] = []
    for k, line in enumerate(run_file.read_text(encoding="latin-1").splitlines(), 1):
        words = line.split()
        if len(words) == 2 and words[0] in ("voice", "phoneset") and not names:
            fields[words[0]] = words[1]
        elif len(words) == 1:
            names.append(words[0])
        elif words:
            raise InputError(f"not a festvis.scm run file line: {line[:60]!r}",
                             file=run_file, line=k)
    by_name = {p.name: p for p in everything}
    missing = [n for n in names if n not in by_name]
    if missing:
        raise InputError(f"the latest run's utterance {missing[0]!r} is missing from the "
                         f"directory (its .wav with a .segs or .utt)", file=run_file)
    if not names:
        raise InputError("the latest run saved no utterance", file=run_file)
    parts = tuple(by_name[n] for n in names)
    return RunParts(parts, fields.get("voice", ""), fields.get("phoneset", ""),
                    len(everything) - len(parts), True)


def join_utterances(
    parts: Sequence[tuple[Utterance, float]],
    *,
    silences: Sequence[str] = ("pau",),
    source: str | None = None,
) -> tuple[Utterance, list[float]]:
    """Join utterances that are played one after another on one time axis.

    Parameters
    ----------
    parts
        ``(utterance, seconds)`` pairs: each utterance's segments (times from 0)
        and the length in seconds of its wave.
    silences
        The phone set's silence labels. Each part is made to last exactly as long
        as its slot: a trailing silence is stretched to the end of the wave, or a
        silence segment is added where the wave goes on after a phone (labelled
        like the first silence in the parts, else ``silences[0]``).
    source
        What to record as the joined utterance's source.

    Returns
    -------
    utterance, slots
        The joined utterance (raw labels, contiguous from 0) and each part's slot
        length in seconds: ``max(wave length, end of its last segment)``; a wave
        shorter than its segments is to be padded with silence to its slot.
    """
    used = [s.label for utt, _ in parts for s in utt.segments if s.label in silences]
    pause = used[0] if used else (silences[0] if silences else "pau")
    segments: list[Segment] = []
    words: list[Word] = []
    notes: list[str] = []
    slots: list[float] = []
    offset = 0.0
    for utt, seconds in parts:
        slot = max(seconds, utt.end)
        for s in utt.segments:
            segments.append(replace(s, start=s.start + offset, end=s.end + offset))
        for w in utt.words:
            words.append(replace(w, start=w.start + offset, end=w.end + offset))
        end = offset + slot
        if not segments or segments[-1].end < end - 1e-9:
            last = segments[-1] if segments else None
            if last is not None and last.label in silences:
                segments[-1] = replace(last, end=end)
            else:
                segments.append(Segment(pause, last.end if last else offset, end))
        for note in utt.notes:
            # a part's own wave is no longer its audio: the joined wave is
            if note not in notes and not note.startswith("audio: "):
                notes.append(note)
        slots.append(slot)
        offset = end
    first = parts[0][0] if parts else Utterance([])
    joined = Utterance(segments, phoneset=first.phoneset, source=source, format=first.format,
                       words=words, notes=notes)
    return joined, slots


def collect(
    bases: Sequence[Path],
    wave_out: Path,
    *,
    silences: Sequence[str] = SILENCES,
) -> tuple[Utterance, list[str]]:
    """Join the plugin's numbered files into one utterance and one wave.

    Parameters
    ----------
    bases
        Base paths (``.../utt0001``): the segments are read from each ``.segs``
        (else ``.utt``), the words from the ``.utt`` where there is one, and the
        ``.wav`` files are joined, in the given order.
    wave_out
        Where to write the joined wave (a single part's wave is copied there too).
    silences
        The phone set's silence labels (Festival ``PhoneSet.silences``).

    Returns
    -------
    utterance, notes
        The joined utterance, its ``audio`` set to ``wave_out``, and notes.
    """
    from ..errors import FestvisError
    from ..readers import read

    parts = []
    notes: list[str] = []
    for base in bases:
        utt_file, segs_file = base.with_suffix(".utt"), base.with_suffix(".segs")
        if segs_file.is_file():
            utt = read(segs_file, "festival-segs")
            if utt_file.is_file():
                # The words are a bonus: a reader problem with them must not stop the video.
                try:
                    utt.words = list(read(utt_file, "est-utt").words)
                except FestvisError as exc:
                    notes.append(f"words not read: {exc}")
        else:
            utt = read(utt_file, "est-utt")
        parts.append((utt, wave_seconds(base.with_suffix(".wav"))))
    source = str(bases[0].parent) if len(bases) > 1 else str(bases[0])
    joined, slots = join_utterances(parts, silences=silences or ("pau",), source=source)
    join_waves([b.with_suffix(".wav") for b in bases], slots, wave_out)
    joined.audio = wave_out
    if len(bases) > 1:
        notes.append(f"Festival made {len(bases)} utterances of the text; they are joined")
    return joined, notes


def format_segs(utt: Utterance) -> str:
    """Return ``utt``'s segments as an xlabel file, as Festival's ``utt.save.segs`` writes it.

    End times in seconds with 4 decimals, colour field 100, the raw labels.
    """
    lines = ["#"]
    lines += [f"{s.end:.4f} 100 {s.label}" for s in utt.segments]
    return "\n".join(lines) + "\n"


def write_segs(utt: Utterance, path: str | os.PathLike[str]) -> Path:
    """Write ``utt``'s segments to ``path`` as a Festival segment (xlabel) file, atomically."""
    from ..fileio import write_text_atomic

    write_text_atomic(path, format_segs(utt), encoding="latin-1")
    return Path(path)
