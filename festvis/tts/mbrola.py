"""Making the audio of a ``.pho`` file with an installed MBROLA.

MBROLA (``mbrola VOICE input.pho output.wav``) turns the same ``.pho`` that
festvis animates into speech, so the video and the audio come from one file:
the wave lasts what the ``.pho`` durations add up to (to within a few
milliseconds, MBROLA's pitch-period granularity). Neither the program nor its
voices are Python packages: they are looked up on the system, and a missing one
is a :class:`~festvis.errors.ToolError` that says what is missing and where
festvis looked. On Debian they are in the ``contrib``/``non-free`` components:
``apt-get install mbrola mbrola-de1 mbrola-de2``.

Voices are found as given (a path to a voice database file, or to the
directory that holds it), or by name (``de1``; espeak-ng's ``mb-de1`` works
too) in ``$MBROLA_VOICES`` (a ``:``-separated list of directories, festvis's own
variable) and then in the places the Debian ``mbrola-*`` packages, espeak-ng and
IMS German Festival installations use: ``DIR/NAME/NAME``, ``DIR/NAME`` for
``DIR`` in :data:`VOICE_DIRS`.

MBROLA's own failures become one line naming the ``.pho`` file: a diphone the
voice lacks (a phone outside its phone set, or a pair it never recorded) names
the line of the ``.pho`` where it occurs; ``ignore_missing_diphones=True``
(MBROLA's ``-e``) replaces such diphones by silence instead.
"""

from __future__ import annotations

import contextlib
import os
import re
import shlex
import signal
import subprocess
from collections.abc import Iterator, Sequence
from pathlib import Path

from ..errors import FestvisError, InputError, ToolError
from ..fileio import atomic_path, check_input_file
from . import find_program

#: Directories searched for voices by name, after ``$MBROLA_VOICES``
#: (Debian's ``mbrola-*`` packages install ``/usr/share/mbrola/NAME/NAME``).
VOICE_DIRS = (
    "/usr/share/mbrola",
    "/usr/share/mbrola/voices",
    "/usr/local/share/mbrola",
    "/usr/lib/mbrola",
    "/usr/local/lib/mbrola",
    "/opt/mbrola",
)

#: The first bytes of every MBROLA voice database.
_MAGIC = b"MBROLA"

_INSTALL_HINT = ("install it (Debian: enable the contrib and non-free components, then "
                 "apt-get install mbrola; elsewhere https://github.com/numediart/MBROLA) and put "
                 "the mbrola program on PATH")

# What MBROLA prints for a diphone its voice lacks (fatal, or with -e a warning).
_MISSING_FATAL = re.compile(r"Unknown recovery for (\S+?)-(\S+) segment")
_MISSING_WARNING = re.compile(r"Warning: (\S+?)-(\S+) unknown")
_BAD_LINE = re.compile(r"Fatal error in line:(.*)")


def mbrola_program(program: str | os.PathLike[str] | None = None) -> str:
    """Return the MBROLA executable.

    Raises
    ------
    ToolError
        If ``program`` (default ``mbrola`` on ``PATH``) cannot be found.
    """
    return find_program(program, "mbrola", "MBROLA", _INSTALL_HINT)


def voice_candidates(voice: str, search_dirs: Sequence[str | os.PathLike[str]] | None = None
                     ) -> list[Path]:
    """Return the paths where voice ``voice`` is looked for, in order.

    Parameters
    ----------
    voice
        A voice name (``"de1"``, or espeak-ng's ``"mb-de1"``), a path to a voice
        database file, or a path to the directory holding it (``DIR/de1`` for
        ``DIR/de1/de1``).
    search_dirs
        Directories to search by name; default ``$MBROLA_VOICES`` then :data:`VOICE_DIRS`.
    """
    given = Path(voice).expanduser()
    if given.is_dir():
        return [given / given.name]
    if os.sep in voice or given.is_file():
        return [given]
    if search_dirs is None:
        env = [d for d in os.environ.get("MBROLA_VOICES", "").split(os.pathsep) if d]
        search_dirs = [*env, *VOICE_DIRS]
    names = [voice]
    if voice.startswith("mb-") and len(voice) > 3:
        names.append(voice[3:])  # espeak-ng calls MBROLA voice de1 "mb-de1"
    out: list[Path] = []
    for name in names:
        for d in search_dirs:
            out += [Path(d) / name / name, Path(d) / name]
    return out


def find_voice(voice: str, search_dirs: Sequence[str | os.PathLike[str]] | None = None) -> Path:
    """Return the voice database file of ``voice``.

    Raises
    ------
    ToolError
        If it is not found; the message lists every place looked at.
    """
    candidates = voice_candidates(voice, search_dirs)
    for c in candidates:
        if c.is_file():
            return c
    looked = ", ".join(str(c) for c in candidates)
    package = Path(voice).name.removeprefix("mb-")
    raise ToolError(f"MBROLA voice '{voice}' not found (looked at: {looked}); install it "
                    f"(Debian, contrib/non-free: apt-get install mbrola-{package}), "
                    "set MBROLA_VOICES to its directory, or give the voice file's path")


def check_voice_database(database: Path) -> None:
    """Check that ``database`` is an MBROLA voice file (it starts with ``MBROLA``).

    Raises
    ------
    ToolError
        If it cannot be read or is something else (a readme, a zip archive).
    """
    try:
        with open(database, "rb") as f:
            head = f.read(len(_MAGIC))
    except OSError as exc:
        raise ToolError(f"cannot read MBROLA voice {database}: {exc.strerror}") from None
    if head != _MAGIC:
        raise ToolError(f"{database} is not an MBROLA voice database (it does not start "
                        f"with {_MAGIC.decode()!r}); give the voice file itself, e.g. "
                        "/usr/share/mbrola/de1/de1")


def mbrola_command(
    exe: str, database: Path, pho: Path, wav: Path, *, ignore_missing_diphones: bool = False
) -> list[str]:
    """Return the MBROLA command line that writes ``wav`` from ``pho``.

    Paths are made absolute so that a file name starting with ``-`` is never
    taken for an option.
    """
    cmd = [exe]
    if ignore_missing_diphones:
        cmd.append("-e")
    return [*cmd, str(database.absolute()), str(pho.absolute()), str(wav.absolute())]


def _diphone_line(pho: Path, first: str, second: str) -> int | None:
    """The ``.pho`` line of the first phone ``second`` that follows a ``first``, if any."""
    from ..readers import read

    try:
        segments = read(pho, "pho").segments
    except (FestvisError, OSError):  # a line number is a courtesy; MBROLA's message stands
        return None
    labels = ["_", *(s.label for s in segments)]  # MBROLA starts from silence
    lines = [None, *(s.line for s in segments)]
    for i in range(1, len(labels)):
        if labels[i - 1] == first and labels[i] == second:
            return lines[i]
    return None


def _content_line(pho: Path, text: str) -> int | None:
    """The line of ``pho`` whose words are those of ``text`` (MBROLA quotes bad lines)."""
    words = text.split()
    try:
        lines = pho.read_text(encoding="latin-1").splitlines()
    except OSError:
        return None
    for n, line in enumerate(lines, start=1):
        if line.split() == words:
            return n
    return None


def explain_failure(pho: Path, voice: str, database: Path, returncode: int, output: str
                    ) -> InputError | ToolError:
    """Turn MBROLA's exit status and messages into one error naming ``pho``.

    A diphone the voice lacks and a line MBROLA cannot parse are faults of the
    ``.pho`` for this voice (:class:`InputError` with the line); anything else is
    MBROLA failing (:class:`ToolError` quoting its message).
    """
    missing = _MISSING_FATAL.search(output)
    if missing:
        first, second = missing.groups()
        unknown = sorted({f"{a}-{b}" for a, b in _MISSING_WARNING.findall(output)})
        also = f" (MBROLA also lacks {', '.join(unknown)})" if len(unknown) > 1 else ""
        return InputError(
            f"MBROLA voice '{voice}' ({database}) has no diphone {first}-{second}{also}: a "
            f"phone not in the voice's phone set, or a sequence it cannot say; fix the "
            f".pho, use another voice, or have missing diphones said as silence "
            f"(festvis render --mbrola-ignore-missing, i.e. MBROLA's -e: mbrola -e "
            f"{shlex.quote(str(database))} {shlex.quote(str(pho))} speech.wav)",
            file=pho, line=_diphone_line(pho, first, second))
    bad = _BAD_LINE.search(output)
    if bad:
        return InputError(f"MBROLA cannot read the line {bad.group(1).strip()!r}: "
                          + _one_line(output), file=pho,
                          line=_content_line(pho, bad.group(1)))
    if returncode < 0:
        try:
            name = signal.Signals(-returncode).name
        except ValueError:
            name = f"signal {-returncode}"
        said = _one_line(output)
        return ToolError(f"MBROLA crashed ({name}) with voice {database}: a damaged or "
                         f"incompatible voice file?{' ' + said if said else ''}", file=pho)
    return ToolError(f"MBROLA failed with voice {database} (exit status {returncode}): "
                     f"{_one_line(output) or 'no message'}", file=pho)


def _one_line(output: str) -> str:
    return " | ".join(ln.strip() for ln in output.splitlines() if ln.strip() != "????"
                      and ln.strip())


def synthesize(
    pho_path: str | os.PathLike[str],
    voice: str,
    wav_out: str | os.PathLike[str],
    *,
    program: str | os.PathLike[str] | None = None,
    ignore_missing_diphones: bool = False,
    timeout: float | None = None,
) -> Path:
    """Synthesize the audio of an MBROLA ``.pho`` file with an installed MBROLA.

    Parameters
    ----------
    pho_path
        The ``.pho`` file (the same one festvis renders). Not ``"-"``: a caller
        that read standard input writes it to a file first.
    voice
        MBROLA voice name (``"de1"``), or path of its database file (or directory).
    wav_out
        The wave file to write: RIFF, 16-bit mono at the voice's sample rate
        (16 kHz for the German voices), whatever its suffix. Written
        atomically: on failure nothing is left there.
    program
        The MBROLA executable; default ``mbrola`` on ``PATH``.
    ignore_missing_diphones
        Pass ``-e``: MBROLA replaces diphones the voice lacks by silence instead
        of stopping.
    timeout
        Seconds to allow MBROLA, or ``None``.

    Returns
    -------
    Path
        ``wav_out``.

    Raises
    ------
    InputError
        If ``pho_path`` does not exist, if the voice lacks one of its diphones
        (the error names the line), or if MBROLA cannot parse one of its lines.
    ToolError
        If MBROLA or the voice is missing, or MBROLA fails otherwise (its
        message is quoted).
    """
    pho = Path(pho_path)
    if str(pho_path) == "-":
        raise InputError("MBROLA needs the .pho as a file, not standard input", file="-")
    check_input_file(pho, "segmentation")  # a regular file, noted as this command's input
    exe = mbrola_program(program)
    database = find_voice(voice)
    check_voice_database(database)
    out = Path(wav_out)
    with atomic_path(out) as tmp:
        # MBROLA picks the audio format from the output's extension: always ".wav".
        target = tmp if tmp.suffix.lower() == ".wav" else tmp.with_name(tmp.name + ".wav")
        try:
            _run(exe, database, pho, target, voice, ignore_missing_diphones, timeout)
            if target != tmp:
                os.replace(target, tmp)
        finally:
            if target != tmp:
                target.unlink(missing_ok=True)
    return out


def _run(exe: str, database: Path, pho: Path, target: Path, voice: str,
         ignore_missing_diphones: bool, timeout: float | None) -> None:
    cmd = mbrola_command(exe, database, pho, target,
                         ignore_missing_diphones=ignore_missing_diphones)
    try:
        proc = subprocess.run(cmd, stdin=subprocess.DEVNULL, capture_output=True,
                              timeout=timeout, check=False)
    except subprocess.TimeoutExpired:
        raise ToolError(f"MBROLA did not finish within {timeout:g} s", file=pho) from None
    except OSError as exc:
        raise ToolError(f"cannot run MBROLA ({exe}): {exc.strerror}", file=pho) from None
    output = (proc.stderr + proc.stdout).decode("latin-1")
    if proc.returncode != 0:
        raise explain_failure(pho, voice, database, proc.returncode, output)
    if not target.is_file() or target.stat().st_size <= 44:  # a RIFF header, no samples
        raise InputError(f"MBROLA made no sound with voice {database} (no phones with a "
                         "duration in the file?)", file=pho)


#: The name standard input goes by in messages about a ``.pho`` read from it.
STDIN_NAME = "<stdin>"


@contextlib.contextmanager
def pho_file(path: str, tmpdir: str | os.PathLike[str]) -> Iterator[Path]:
    """A ``.pho`` that MBROLA can open: ``path`` itself, or standard input saved to a file.

    MBROLA reads its input file by name, so a ``.pho`` piped in (``espeak-ng -v mb-de1
    --pho ... | festvis render - --mbrola de1``) is saved into ``tmpdir`` first; errors
    raised inside the block that name that file name standard input instead, as the
    reader's own messages do.
    """
    if path != "-":
        yield Path(path)
        return
    from ..fileio import read_input_bytes

    saved = Path(tmpdir) / "stdin.pho"
    saved.write_bytes(read_input_bytes("-"))
    try:
        yield saved
    except FestvisError as exc:
        if exc.file is not None and Path(exc.file) == saved:
            exc.file = STDIN_NAME
        message = getattr(exc, "message", None)
        if isinstance(message, str) and str(saved) in message:
            exc.message = message.replace(str(saved), STDIN_NAME)
        raise
