"""Making the audio of a ``.pho`` file with an installed MBROLA.

MBROLA (``mbrola VOICE input.pho output.wav``) turns the same ``.pho`` that
festvis animates into speech, so the video and the audio come from one file.
Neither the program nor its voices are Python packages: they are looked up on
the system, and a missing one is a :class:`~festvis.errors.ToolError` that says
what is missing and where festvis looked.

Voices are found as given (a path to a voice database file), or by name in
``$MBROLA_VOICES`` (a ``:``-separated list of directories, festvis's own
variable) and then in the places the Debian ``mbrola-*`` packages, espeak-ng and
IMS German Festival installations use: ``DIR/NAME/NAME``, ``DIR/NAME`` for
``DIR`` in ``/usr/share/mbrola``, ``/usr/local/share/mbrola``,
``/usr/lib/mbrola``, ``/usr/local/lib/mbrola``, ``/opt/mbrola``.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from collections.abc import Sequence
from pathlib import Path

from ..errors import InputError, ToolError
from ..fileio import atomic_path

#: Directories searched for voices by name, after ``$MBROLA_VOICES``.
VOICE_DIRS = (
    "/usr/share/mbrola",
    "/usr/local/share/mbrola",
    "/usr/lib/mbrola",
    "/usr/local/lib/mbrola",
    "/opt/mbrola",
)

_INSTALL_HINT = ("install MBROLA (https://github.com/numediart/MBROLA; Debian/Ubuntu where "
                 "packaged: apt-get install mbrola) and put the mbrola program on PATH")


def mbrola_program(program: str | os.PathLike[str] | None = None) -> str:
    """Return the MBROLA executable.

    Raises
    ------
    ToolError
        If ``program`` (default ``mbrola`` on ``PATH``) cannot be found.
    """
    name = "mbrola" if program is None else os.fspath(program)
    found = shutil.which(name)
    if found is None:
        where = "on PATH" if os.sep not in name else "there"
        raise ToolError(f"MBROLA ('{name}') is not installed or not found {where}; "
                        + _INSTALL_HINT)
    return found


def voice_candidates(voice: str, search_dirs: Sequence[str | os.PathLike[str]] | None = None
                     ) -> list[Path]:
    """Return the paths where voice ``voice`` is looked for, in order.

    Parameters
    ----------
    voice
        A voice name (``"de1"``) or a path to a voice database file.
    search_dirs
        Directories to search by name; default ``$MBROLA_VOICES`` then :data:`VOICE_DIRS`.
    """
    given = Path(voice).expanduser()
    if os.sep in voice or given.is_file():
        return [given]
    if search_dirs is None:
        env = [d for d in os.environ.get("MBROLA_VOICES", "").split(os.pathsep) if d]
        search_dirs = [*env, *VOICE_DIRS]
    out: list[Path] = []
    for d in search_dirs:
        out += [Path(d) / voice / voice, Path(d) / voice]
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
    raise ToolError(f"MBROLA voice '{voice}' not found (looked at: {looked}); install it "
                    f"(Debian/Ubuntu where packaged: apt-get install mbrola-{Path(voice).name}), "
                    "set MBROLA_VOICES to its directory, or give the voice file's path")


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
        MBROLA voice name (``"de1"``) or path of its database file.
    wav_out
        The wave file to write (RIFF, the voice's sample rate, 16 kHz for most).
        Written atomically: on failure nothing is left there.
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
        If ``pho_path`` does not exist.
    ToolError
        If MBROLA or the voice is missing, or MBROLA fails (its message is quoted).
    """
    pho = Path(pho_path)
    if str(pho_path) == "-":
        raise InputError("MBROLA needs the .pho as a file, not standard input", file="-")
    if not pho.is_file():
        raise InputError("no such file", file=pho)
    exe = mbrola_program(program)
    database = find_voice(voice)
    out = Path(wav_out)
    cmd = [exe]
    if ignore_missing_diphones:
        cmd.append("-e")
    with atomic_path(out) as tmp:
        # The temporary name keeps the ".wav" suffix: MBROLA picks RIFF by extension.
        try:
            proc = subprocess.run([*cmd, str(database), str(pho), str(tmp)],
                                  stdin=subprocess.DEVNULL, capture_output=True,
                                  timeout=timeout, check=False)
        except subprocess.TimeoutExpired:
            raise ToolError(f"MBROLA did not finish within {timeout:g} s") from None
        except OSError as exc:
            raise ToolError(f"cannot run MBROLA ({exe}): {exc.strerror}") from None
        message = " | ".join(ln.strip() for ln in
                             (proc.stderr + proc.stdout).decode("latin-1").splitlines()
                             if ln.strip())
        if proc.returncode != 0 or not tmp.is_file() or tmp.stat().st_size <= 44:
            raise ToolError(f"MBROLA failed on {pho} with voice {database} "
                            f"(exit status {proc.returncode}): {message or 'no message'}")
    return out
