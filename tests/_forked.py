"""Running a test body in a forked child (as another user, or with less memory), and
reading a command's one-line error: shared by the file-safety tests (issue 18)."""

from __future__ import annotations

import os
import pwd
import resource
from collections.abc import Callable


def one_error_line(err: str) -> str:
    """The single ``festvis: error:`` line of ``err`` (no traceback, nothing else)."""
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("festvis: error:"), err
    assert "Traceback" not in err
    return lines[0]


def run_forked(body: Callable[[], str], setup: Callable[[], None] = lambda: None) -> str:
    """Run ``setup()`` then ``body()`` in a forked child; return what ``body`` returned,
    or ``"ExceptionName: message"`` if either raised."""
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child
        code = 1
        try:
            os.close(read)
            setup()
            os.write(write, body().encode())
            code = 0
        except BaseException as exc:
            os.write(write, f"{type(exc).__name__}: {exc}".encode())
        finally:
            os._exit(code)
    os.close(write)
    with os.fdopen(read) as pipe:
        message = pipe.read()
    os.waitpid(pid, 0)
    return message


def become_nobody() -> None:
    """Drop to user nobody (the tests run as root, which ignores file permissions)."""
    nobody = pwd.getpwnam("nobody")
    if os.getuid() == 0:
        os.setgid(nobody.pw_gid)
        os.setuid(nobody.pw_uid)


def address_space() -> int:
    """This process's address space in bytes."""
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")


def limit_memory(limit_bytes: int) -> Callable[[], None]:
    """A ``setup`` that allows ``limit_bytes`` more address space than is in use."""
    def setup() -> None:
        _soft, hard = resource.getrlimit(resource.RLIMIT_AS)
        resource.setrlimit(resource.RLIMIT_AS, (address_space() + limit_bytes, hard))
    return setup
