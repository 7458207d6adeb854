"""Small I/O helpers shared by every reader and writer: the one place for file safety.

Outputs
    Every output is written to a temporary next to its target and renamed into place
    (:func:`atomic_path`, :func:`commit`), so an interrupted or failing run never leaves
    a half-written file. Before the rename, the target is compared (by device and inode,
    so through symbolic and hard links) with every input the running command has read:
    an output is never written over an input of the same command.
Temporaries
    Every temporary festvis makes is named ``.festvis-tmp-PID-XXXXXXXX.NAME`` (files and
    folders beside a target) or ``festvis-tmp-PID-XXXXXXXX-WHAT`` (private folders in the
    system's temporary directory), and recorded, before it is made, in a journal of the
    process (``$FESTVIS_STATE_DIR``, default ``$XDG_STATE_HOME/festvis`` or
    ``~/.local/state/festvis``). A later run removes what the journal of a dead process
    lists, and nothing else (:func:`remove_stale_temporaries`).
Inputs
    Inputs must be regular files (or standard input), and no larger than the limit of
    their kind (:data:`SIZE_LIMITS`), checked before reading.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import secrets
import shutil
import stat
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from .errors import InputError, OutputError

_MIB = 1024 * 1024

#: Largest input of each kind, in bytes, checked before a byte is read. Real files are
#: far smaller (a TextGrid of an hour of speech is about 5 MiB); the limits only stop a
#: device such as ``/dev/zero`` or a mistaken multi-gigabyte file from filling memory.
SIZE_LIMITS: dict[str, int] = {
    "segmentation": 64 * _MIB,  # TextGrid, MBROLA .pho, xlabel, EST utterance, HTK .lab
    "text": 16 * _MIB,  # text to synthesize
    "toml": 16 * _MIB,  # corpus TOML, viseme maps, parameter tables, batch configs
    "csv": 256 * _MIB,  # corpus points, visemes and triangles
    "json": 16 * _MIB,  # landmark files, records
    "manifest": 64 * _MIB,  # batch manifests (CSV or JSONL)
    "model": 256 * _MIB,  # model .npz, the archive and the sum of its decompressed members
    "image": 64 * _MIB,  # photos and textures (and at most IMAGE_MAX_PIXELS pixels)
    "audio": 1024 * _MIB,  # WAV and other sound files
}
#: Largest image festvis decodes, in pixels (a 8000 x 6000 photo is 48 million).
IMAGE_MAX_PIXELS = 64_000_000


# -- inputs of the running command -------------------------------------------------------

#: (st_dev, st_ino) -> name of every input read while a command runs (None: no command).
_inputs: dict[tuple[int, int], str] | None = None
#: The interrupt a signal asked the running command for (see :func:`request_stop`).
_stop: type[BaseException] | None = None


@contextlib.contextmanager
def command_scope() -> Iterator[None]:
    """Run a command: remember its inputs, refuse outputs over them, sweep stale temporaries.

    The CLI runs every command in one; library calls outside a scope are not checked
    (a program may well rewrite a file it read earlier).
    """
    global _inputs, _stop
    previous = _inputs
    _inputs = dict(previous or {})  # a scope inside a command keeps the command's inputs
    if previous is None:
        _stop = None
    with contextlib.suppress(OSError):
        remove_stale_temporaries()
    try:
        yield
    finally:
        _inputs = previous


def request_stop(kind: type[BaseException]) -> None:
    """Remember that a signal asked the running command to stop with ``kind`` (an
    interrupt the signal handler raises as well).

    Python drops an exception that a signal handler raises while it runs a callback it
    cannot raise from (an at-fork hook, which every ``subprocess`` start runs; a
    finalizer): the command would go on and write its output. :func:`check_stop`
    raises it again where it matters: before an output is put in place (:func:`commit`)
    and when the command ends.
    """
    global _stop
    _stop = kind


def check_stop() -> None:
    """Raise the interrupt a signal asked for (:func:`request_stop`), if any."""
    if _stop is not None:
        raise _stop()


def note_input(path: str | os.PathLike[str]) -> None:
    """Remember ``path`` (the file it resolves to) as an input of the running command."""
    if _inputs is None or str(path) == "-":
        return
    try:
        st = os.stat(path)
    except OSError:
        return
    _inputs[(st.st_dev, st.st_ino)] = str(path)


def check_not_input(target: str | os.PathLike[str]) -> None:
    """Refuse ``target`` if it is (through any link) an input of the running command.

    Raises
    ------
    OutputError
        Naming the output and the input it would destroy.
    """
    if not _inputs:
        return
    try:
        st = os.stat(target)
    except OSError:
        return
    name = _inputs.get((st.st_dev, st.st_ino))
    if name is not None:
        same = "" if os.path.abspath(name) == os.path.abspath(target) else f" ({name})"
        raise OutputError(f"refusing to write over an input of this command{same}",
                          file=target)


def remove_output(path: str | os.PathLike[str]) -> None:
    """Delete an output of the running command (a stale one, or one a failure left
    inconsistent) -- unless it is one of the command's inputs, which is left alone."""
    if _inputs:
        try:
            st = os.stat(path)
        except OSError:
            st = None
        if st is not None and (st.st_dev, st.st_ino) in _inputs:
            return
    with contextlib.suppress(FileNotFoundError):
        os.unlink(path)


# -- temporaries ---------------------------------------------------------------------------

TEMP_PREFIX = "festvis-tmp-"
#: Names festvis gives its temporaries (beside a target: with a leading dot).
_TEMP_NAME = re.compile(r"^\.?festvis-tmp-(\d+)-[0-9a-f]{8}[.-]")
_journal: tuple[int, Path] | None = None
_mine: set[str] = set()
#: temporary -> the output it becomes (to name the output, not the temporary, in errors)
_targets: dict[str, Path] = {}


def file_problem(path: str | os.PathLike[str]) -> str | None:
    """Why ``path`` is not a readable regular file, in a user's words; ``None`` if it is.

    ``Path.is_file`` raises for names the system refuses (too long, a loop of links,
    a folder not searchable), which would escape as a traceback; this says it.
    """
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return "no such file"
    except OSError as exc:
        return (exc.strerror or "cannot be read").lower()
    except ValueError:  # a NUL character: no file can have that name
        return "not a file name (it holds a NUL character)"
    if stat.S_ISDIR(st.st_mode):
        return "is a directory"
    if not stat.S_ISREG(st.st_mode):
        return "is not a regular file"
    return None


def user_name(path: str | os.PathLike[str]) -> Path:
    """The output a festvis temporary will become (``path`` itself if it is none)."""
    p = Path(path)
    while str(p) in _targets:
        p = _targets[str(p)]
    return p


def state_dir() -> Path:
    """The folder of the temporaries' journals (``FESTVIS_STATE_DIR`` overrides it)."""
    env = os.environ.get("FESTVIS_STATE_DIR")
    if env:
        return Path(env)
    base = os.environ.get("XDG_STATE_HOME") or os.path.join(os.path.expanduser("~"),
                                                            ".local", "state")
    return Path(base) / "festvis"


def _process_start(pid: int) -> str:
    """The start time of process ``pid`` (Linux clock ticks; ``""`` elsewhere or if gone)."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            stat = fh.read().decode("ascii", "replace")
        return stat.rsplit(")", 1)[1].split()[19]
    except (OSError, IndexError):
        return ""


def _journal_path() -> Path | None:
    """This process's journal (made on first use; ``None`` if it cannot be written)."""
    global _journal, _mine
    pid = os.getpid()
    if _journal is not None and _journal[0] == pid:
        return _journal[1]
    _mine = set()  # a forked child starts its own journal
    folder = state_dir()
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    path = folder / f"{pid}-{_process_start(pid) or 'x'}.temporaries"
    _journal = (pid, path)
    return path


def _record(line: str) -> None:
    journal = _journal_path()
    if journal is None:
        return
    with contextlib.suppress(OSError), open(journal, "a", encoding="utf-8") as fh:
        fh.write(line + "\n")


def new_temporary_name(folder: str | os.PathLike[str], name: str, *, hidden: bool = True) -> Path:
    """A fresh festvis temporary path in ``folder`` for ``name``, recorded in the journal.

    Nothing is made; call :func:`forget_temporary` once it is renamed or removed.
    """
    stem = f"{'.' if hidden else ''}{TEMP_PREFIX}{os.getpid()}-{secrets.token_hex(4)}"
    path = Path(os.path.abspath(os.path.join(folder, f"{stem}.{name}" if hidden
                                             else f"{stem}-{name}")))
    _journal_path()
    _mine.add(str(path))
    _record("+" + str(path))
    return path


def forget_temporary(path: str | os.PathLike[str]) -> None:
    """Strike ``path`` from the journal (it was renamed into place or removed)."""
    path = os.path.abspath(path)
    _targets.pop(path, None)
    if path not in _mine:
        return
    _mine.discard(path)
    _record("-" + path)
    if not _mine and _journal is not None and _journal[0] == os.getpid():
        with contextlib.suppress(OSError):
            _journal[1].unlink()


def remove_temporary(path: str | os.PathLike[str]) -> None:
    """Remove a temporary file or folder festvis made (recursively), and forget it."""
    p = Path(path)
    if p.is_dir() and not p.is_symlink():
        shutil.rmtree(p, ignore_errors=True)
    else:
        with contextlib.suppress(OSError):
            p.unlink()
    forget_temporary(p)


def remove_my_temporaries() -> None:
    """Remove every temporary this process recorded and has not yet renamed or removed
    (for a process that must stop at once: its parent died, a signal arrived)."""
    if _journal is None or _journal[0] != os.getpid():
        return
    for name in sorted(_mine, key=len, reverse=True):
        remove_temporary(name)


def private_tempdir(what: str) -> Path:
    """Make a private folder in the system's temporary directory (recorded; remove with
    :func:`remove_temporary`)."""
    for _ in range(100):
        path = new_temporary_name(tempfile.gettempdir(), what, hidden=False)
        try:
            os.mkdir(path, 0o700)
        except FileExistsError:
            forget_temporary(path)
            continue
        return path
    raise OutputError("cannot make a temporary folder", file=tempfile.gettempdir())


@contextlib.contextmanager
def private_temporary_directory(what: str) -> Iterator[str]:
    """A recorded private folder in the system's temporary directory, removed on exit
    (as :class:`tempfile.TemporaryDirectory`, but a killed run's is removed by the next)."""
    path = private_tempdir(what)
    try:
        yield str(path)
    finally:
        remove_temporary(path)


def _alive(pid: int, start: str) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass
    return start in ("x", "") or _process_start(pid) in ("", start)


def remove_stale_temporaries(within: str | os.PathLike[str] | None = None) -> list[Path]:
    """Remove the temporaries that dead festvis processes recorded; return them.

    Only paths a journal lists, named as festvis names its temporaries, are touched
    (never a user's file that merely looks like one); with ``within``, only those inside
    that folder, at any depth (the journal keeps the others).
    """
    root = None if within is None else Path(os.path.abspath(within))
    removed: list[Path] = []
    directory = state_dir()
    try:
        journals = sorted(directory.glob("*.temporaries"))
    except OSError:
        return removed
    for journal in journals:
        m = re.fullmatch(r"(\d+)-(\w+)\.temporaries", journal.name)
        if not m or int(m.group(1)) == os.getpid() or _alive(int(m.group(1)), m.group(2)):
            continue
        try:
            lines = journal.read_text(encoding="utf-8").splitlines()
        except OSError:
            continue
        listed: dict[str, None] = {}
        for line in lines:
            if line.startswith("+"):
                listed[line[1:]] = None
            elif line.startswith("-"):
                listed.pop(line[1:], None)
        keep = []
        for name in listed:
            p = Path(name)
            mm = _TEMP_NAME.match(p.name)
            if not mm or mm.group(1) != m.group(1) or (
                    root is not None and root not in p.parents):
                if mm and mm.group(1) == m.group(1):
                    keep.append(name)
                continue
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p, ignore_errors=True)
            else:
                with contextlib.suppress(OSError):
                    p.unlink()
            if os.path.lexists(p):
                keep.append(name)
            else:
                removed.append(p)
        with contextlib.suppress(OSError):
            if keep:
                journal.write_text("".join(f"+{k}\n" for k in keep), encoding="utf-8")
            else:
                journal.unlink()
    return removed


# -- outputs -------------------------------------------------------------------------------

def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _make_parent(target: Path) -> list[Path]:
    """Make ``target``'s folder if needed; return the folders made (deepest first).

    Raises
    ------
    OutputError
        If the folder cannot be made (a file is in the way, no permission).
    """
    made = _missing_folders(target)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        blocking = next((p for p in (target.parent, *target.parent.parents)
                         if os.path.exists(p) and not os.path.isdir(p)), None)
        why = f"{blocking} is not a directory" if blocking else exc.strerror
        raise OutputError(f"cannot write: {why}", file=target) from None
    return made


def _missing_folders(target: Path) -> list[Path]:
    """The folders above ``target`` that do not exist (deepest first; an unreadable one
    counts as existing)."""
    return [p for p in (target.parent, *target.parent.parents) if not os.path.lexists(p)]


def _remove_folders(made: list[Path]) -> None:
    for folder in made:
        try:
            folder.rmdir()
        except OSError:
            break


def temporary_beside(target: str | os.PathLike[str], *, directory: bool = False) -> Path:
    """Make an empty temporary file (or folder) beside ``target``, recorded in the journal.

    The file keeps ``target``'s name as its end, so tools that choose a format by
    extension (ffmpeg, imageio, matplotlib) behave as for the real name. A file gets the
    permissions a plain ``open()`` would give (0666 less the umask), a folder 0777 less
    the umask.

    Raises
    ------
    OutputError
        If ``target``'s folder cannot be made or written to.
    """
    target = Path(target)
    _make_parent(target)
    for _ in range(100):
        tmp = new_temporary_name(target.parent, target.name)
        try:
            if directory:
                os.mkdir(tmp, 0o777 & ~_umask())
            else:
                os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL,
                                 0o666 & ~_umask()))
        except FileExistsError:
            forget_temporary(tmp)
            continue
        except OSError as exc:
            forget_temporary(tmp)
            raise OutputError(f"cannot write in {user_name(target).parent}: {exc.strerror}",
                              file=user_name(target)) from None
        _targets[str(tmp)] = Path(os.path.abspath(target))
        return tmp
    raise OutputError(f"cannot make a temporary file in {target.parent}", file=target)


def commit(tmp: str | os.PathLike[str], target: str | os.PathLike[str]) -> None:
    """Rename the finished temporary ``tmp`` onto ``target`` (the one rename of every output).

    Raises
    ------
    OutputError
        If ``target`` is an input of the running command, a directory, or cannot be
        written; ``tmp`` is then removed.
    """
    target = Path(target)
    try:
        check_stop()  # a signal whose interrupt was lost on the way: nothing is put in place
        check_not_input(target)
        try:
            os.replace(tmp, target)
        except OSError as exc:
            what = "is a directory" if target.is_dir() else exc.strerror
            raise OutputError(f"cannot write: {what}", file=user_name(target)) from None
    except BaseException:
        remove_temporary(tmp)
        raise
    forget_temporary(tmp)


@contextlib.contextmanager
def atomic_path(target: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path next to ``target``; rename it onto ``target`` on success.

    See :func:`temporary_beside` and :func:`commit`. A missing folder of ``target`` is
    made. On an exception (an interrupt, a full disk) the temporary file, and any
    folder made for it, are removed and ``target`` is left untouched. ``target`` is
    checked against the command's inputs before and after the work.

    Raises
    ------
    OutputError
        If ``target``'s folder cannot be made or written to, ``target`` is a directory,
        an input of the running command, or the disk is full.
    """
    target = Path(target)
    check_not_input(target)
    made = _missing_folders(target)
    tmp_path = temporary_beside(target)
    try:
        yield tmp_path
    except BaseException as exc:
        remove_temporary(tmp_path)
        _remove_folders(made)
        if isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EDQUOT,
                                                      errno.EFBIG):
            raise OutputError(f"cannot write: {exc.strerror}", file=user_name(target)) from None
        raise
    try:
        commit(tmp_path, target)
    except BaseException:
        _remove_folders(made)
        raise


def write_text_atomic(target: str | os.PathLike[str], text: str, encoding: str = "utf-8") -> None:
    """Write ``text`` to ``target`` atomically."""
    with atomic_path(target) as tmp:
        tmp.write_text(text, encoding=encoding)


def write_bytes_atomic(target: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``target`` atomically."""
    with atomic_path(target) as tmp:
        tmp.write_bytes(data)


def check_companion(target: str | os.PathLike[str], main: str | os.PathLike[str],
                    force: bool) -> None:
    """Refuse to replace an existing file that a command writes beside its main output.

    A command told ``-o head.obj`` also writes ``head.mtl`` and ``head.png``; the user
    did not name those, so one that exists is replaced only with ``--force``.

    Raises
    ------
    OutputError
        If ``target`` exists and ``force`` is false.
    """
    if not force and os.path.lexists(target):
        raise OutputError(f"exists and would be replaced as a companion of {main}; "
                          "pass --force to replace it", file=target)


# -- inputs --------------------------------------------------------------------------------

def size_limit(kind: str) -> int:
    """The size limit of input kind ``kind`` in bytes (see :data:`SIZE_LIMITS`)."""
    return SIZE_LIMITS[kind]


def check_input_file(path: str | os.PathLike[str], kind: str, what: str = "file") -> Path:
    """Check that ``path`` is a regular file within the size limit of ``kind``; note it.

    For inputs that a library opens itself (NumPy, Pillow, ffmpeg). Returns the path.

    Raises
    ------
    InputError
        If it is missing, a directory, not a regular file (a device, a FIFO), or larger
        than ``SIZE_LIMITS[kind]``.
    """
    p = Path(path)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise InputError(f"no such {what}", file=p) from None
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror}", file=p) from None
    import stat as _stat

    if _stat.S_ISDIR(st.st_mode):
        raise InputError("is a directory, not a file", file=p)
    if not _stat.S_ISREG(st.st_mode):
        raise InputError("is not a regular file (a device or a pipe?); festvis reads only "
                         "regular files and standard input", file=p)
    limit = SIZE_LIMITS[kind]
    if st.st_size > limit:
        raise InputError(f"is {st.st_size} bytes, more than the {limit // _MIB} MiB festvis "
                         f"reads as {kind} input", file=p)
    note_input(p)
    return p


def _read_limited(fh: Any, limit: int, name: str, kind: str) -> bytes:
    data = fh.read(limit + 1)
    if len(data) > limit:
        raise InputError(f"more than the {limit // _MIB} MiB festvis reads as {kind} input",
                         file=name)
    return data


def read_input_bytes(path: str | os.PathLike[str], kind: str = "segmentation") -> bytes:
    """Read a whole input file, or standard input for ``"-"``, within a size limit.

    Parameters
    ----------
    path
        The file, or ``"-"``.
    kind
        Which limit of :data:`SIZE_LIMITS` applies.

    Raises
    ------
    InputError
        If the file does not exist, is a directory or not a regular file, is larger
        than the limit, or cannot be read.
    """
    limit = SIZE_LIMITS[kind]
    if str(path) == "-":
        return _read_limited(sys.stdin.buffer, limit, "<stdin>", kind)
    p = check_input_file(path, kind)
    try:
        with open(p, "rb") as fh:
            return _read_limited(fh, limit, str(p), kind)
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror}", file=p) from None


def read_image(path: str | os.PathLike[str], what: str = "image", transform: Any = None) -> Any:
    """Decode an image file as an (H, W, 3) uint8 RGB array, within the size limits.

    The file must be a regular file of at most ``SIZE_LIMITS["image"]`` bytes, and its
    header must declare at most :data:`IMAGE_MAX_PIXELS` pixels (checked before the
    pixels are decoded). ``transform`` is applied to the opened image first (EXIF
    orientation).

    Raises
    ------
    InputError
        Naming the file, if it is missing, not an image, or too large.
    """
    import numpy as np
    from PIL import Image, UnidentifiedImageError

    p = check_input_file(path, "image", what)
    try:
        with Image.open(p) as im:
            w, h = im.size
            if w * h > IMAGE_MAX_PIXELS:
                raise InputError(f"the {what} claims {w}x{h} pixels, more than the "
                                 f"{IMAGE_MAX_PIXELS} festvis decodes", file=p)
            if transform is not None:
                im = transform(im)
            return np.asarray(im.convert("RGB"), dtype=np.uint8).copy()
    except Image.DecompressionBombError as exc:
        raise InputError(f"the {what} is too large to decode ({exc})", file=p) from None
    except (UnidentifiedImageError, OSError, ValueError, SyntaxError) as exc:
        raise InputError(f"not an image festvis can read ({exc})", file=p) from None


def read_input_text(path: str | os.PathLike[str], expected: str = "a text file",
                    kind: str = "toml") -> str:
    """Read a whole UTF-8 text input (a byte-order mark is dropped), or standard input.

    Parameters
    ----------
    path
        The file, or ``"-"`` for standard input.
    expected
        What the file should be, for the message when it is not text (``"a TOML
        parameter file"``).
    kind
        Which limit of :data:`SIZE_LIMITS` applies.

    Raises
    ------
    InputError
        As :func:`read_input_bytes`, or if the file is not UTF-8 text.
    """
    data = read_input_bytes(path, kind)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(f"not UTF-8 text ({exc.reason} at byte {exc.start}); expected "
                         f"{expected}", file=path) from None


def parse_toml(text: str, file: str | os.PathLike[str] | None = None) -> dict[str, Any]:
    """Parse TOML text; a syntax error is an :class:`InputError` naming ``file`` and line."""
    import tomllib

    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        m = re.search(r"\(at line (\d+), column \d+\)", str(exc))
        msg = re.sub(r"\s*\(at (line \d+, column \d+|end of document)\)", "", str(exc))
        raise InputError(f"invalid TOML: {msg}", file=file,
                         line=int(m.group(1)) if m else None) from None
    except RecursionError:
        raise InputError("invalid TOML: arrays or tables nested too deeply",
                         file=file) from None


def parse_json(text: str | bytes, file: str | os.PathLike[str] | None = None) -> Any:
    """Parse JSON text; a syntax error or too deep nesting is an :class:`InputError`."""
    import json

    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"invalid JSON: {exc.msg}", file=file, line=exc.lineno) from None
    except RecursionError:
        raise InputError("invalid JSON: nested too deeply", file=file) from None
    except UnicodeDecodeError as exc:
        raise InputError(f"invalid JSON: not UTF-8 ({exc.reason})", file=file) from None


def read_toml(path: str | os.PathLike[str], expected: str = "a TOML file") -> dict[str, Any]:
    """Read and parse a TOML input file (:func:`read_input_text` then :func:`parse_toml`)."""
    return parse_toml(read_input_text(path, expected), path)
