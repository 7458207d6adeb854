"""ctypes binding of the espeak-ng library that the ``espeakng-loader`` wheel ships.

This module talks to the C API (``speak_lib.h``) and nothing else: no NumPy, no festvis
imports, nothing outside the standard library, so that it starts fast when run as a
worker process, by its path, in isolated mode without ``site`` (about 20 ms of
interpreter start instead of about 70 ms for ``python -m festvis.tts._espeak_lib``,
which imports festvis and the site packages)::

    python -I -S .../festvis/tts/_espeak_lib.py  < request.json  > header-line + raw samples

Why a worker process: espeak-ng keeps synthesis state in static variables that neither
``espeak_Terminate`` nor a new ``espeak_Initialize`` resets (the second synthesis of a
text in one process differs from the first by a few samples). A fresh process for each
synthesis gives the same audio for the same text every time, which festvis promises.

With ``--serve`` it is a server that answers many requests, each in a fresh forked
process (:func:`serve`). The request is JSON ``{"text", "voice", "rate", "pitch",
"library", "data"}`` (the last
two: the shared library and data directory of ``espeakng-loader``, which the caller
looks up, since the worker does not see the site packages; without them the worker
imports ``espeakng_loader`` itself); the reply is one JSON line
``{"ok": true, "rate", "n_samples", "phonemes": [[name, ms, textpos], ...], "words":
[[textpos, length, ms], ...]}`` followed by the 16-bit little-endian mono samples, or
``{"ok": false, "kind": "usage"|"tool", "message"}``.
"""

from __future__ import annotations

import contextlib
import ctypes
import json
import os
import sys

# speak_lib.h
AUDIO_OUTPUT_SYNCHRONOUS = 2
POS_CHARACTER = 1
ESPEAK_CHARS_UTF8 = 1  # espeakCHARS_UTF8
ESPEAK_ENDPAUSE = 0x1000  # espeakENDPAUSE
ESPEAK_INITIALIZE_PHONEME_EVENTS = 0x0001  # espeakINITIALIZE_PHONEME_EVENTS
#: espeak-ng's random seed (espeak_ng_SetRandSeed), fixed for reproducible audio
RAND_SEED = 1
ESPEAK_INITIALIZE_DONT_EXIT = 0x8000  # espeakINITIALIZE_DONT_EXIT
EVENT_LIST_TERMINATED = 0
EVENT_WORD = 1
EVENT_PHONEME = 7
ESPEAK_RATE = 1  # espeakRATE
ESPEAK_PITCH = 3  # espeakPITCH
EE_OK = 0


class _EventId(ctypes.Union):
    _fields_ = [("number", ctypes.c_int), ("name", ctypes.c_char_p),
                ("string", ctypes.c_char * 8)]


class _Event(ctypes.Structure):
    """``espeak_EVENT``."""

    _fields_ = [("type", ctypes.c_int), ("unique_identifier", ctypes.c_uint),
                ("text_position", ctypes.c_int), ("length", ctypes.c_int),
                ("audio_position", ctypes.c_int), ("sample", ctypes.c_int),
                ("user_data", ctypes.c_void_p), ("id", _EventId)]


_CALLBACK = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.POINTER(ctypes.c_short), ctypes.c_int,
                             ctypes.POINTER(_Event))


class EspeakError(Exception):
    """A failure with its kind: ``"usage"`` (the caller's mistake) or ``"tool"``."""

    def __init__(self, kind: str, message: str) -> None:
        super().__init__(message)
        self.kind = kind


def loader_paths() -> tuple[str, str]:
    """(shared library, data directory) of espeak-ng as the ``espeakng-loader`` wheel ships
    them."""
    try:
        import espeakng_loader
    except ImportError:
        raise EspeakError("tool", "the espeak-ng front end needs the Python package "
                                    "espeakng-loader (pip install espeakng-loader)") from None
    try:
        return espeakng_loader.get_library_path(), espeakng_loader.get_data_path()
    except RuntimeError as exc:
        raise EspeakError("tool", f"cannot load espeak-ng from espeakng-loader ({exc})") \
            from None


def load_library(library: str | None = None, data: str | None = None):
    """Load and initialize espeak-ng (by default from espeakng-loader, see
    :func:`loader_paths`); return (lib, sample rate)."""
    if library is None or data is None:
        library, data = loader_paths()
    data_path = data
    try:
        lib = ctypes.CDLL(library)
    except OSError as exc:
        raise EspeakError("tool", f"cannot load espeak-ng from espeakng-loader ({exc})") \
            from None
    lib.espeak_Initialize.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_char_p, ctypes.c_int]
    lib.espeak_Initialize.restype = ctypes.c_int
    lib.espeak_SetVoiceByName.argtypes = [ctypes.c_char_p]
    lib.espeak_SetVoiceByName.restype = ctypes.c_int
    lib.espeak_SetSynthCallback.argtypes = [_CALLBACK]
    lib.espeak_SetSynthCallback.restype = None
    lib.espeak_SetParameter.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_int]
    lib.espeak_SetParameter.restype = ctypes.c_int
    lib.espeak_Synth.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_uint, ctypes.c_int,
                                 ctypes.c_uint, ctypes.c_uint, ctypes.POINTER(ctypes.c_uint),
                                 ctypes.c_void_p]
    lib.espeak_Synth.restype = ctypes.c_int
    lib.espeak_Synchronize.restype = ctypes.c_int
    lib.espeak_Terminate.restype = ctypes.c_int
    # the data directory is given explicitly: no system espeak-ng data is ever used
    rate = lib.espeak_Initialize(AUDIO_OUTPUT_SYNCHRONOUS, 0, os.fsencode(data_path),
                                 ESPEAK_INITIALIZE_PHONEME_EVENTS | ESPEAK_INITIALIZE_DONT_EXIT)
    if rate <= 0:
        raise EspeakError("tool", f"espeak-ng failed to initialize with its data at "
                                    f"{data_path}")
    # espeak_Initialize seeds espeak-ng's noise generator (the breath and jitter of the
    # voice variants such as de+f3) with the clock: a fixed seed makes the same text give
    # the same audio whatever second it is said in
    seed = getattr(lib, "espeak_ng_SetRandSeed", None)
    if seed is not None:
        seed.argtypes = [ctypes.c_long]
        seed.restype = None
        seed(RAND_SEED)
    return lib, rate


def speak(text: str, voice: str, rate_wpm: int, pitch: int, library: str | None = None,
          data: str | None = None) -> tuple[dict, bytes]:
    """Synthesize ``text``; return (header dict, raw int16 samples)."""
    lib, sample_rate = load_library(library, data)
    try:
        if lib.espeak_SetVoiceByName(voice.encode("utf-8")) != EE_OK:
            raise EspeakError("usage", f"espeak-ng has no voice {voice!r} "
                                         "(try 'de', 'de+f3', 'de+m2')")
        lib.espeak_SetParameter(ESPEAK_RATE, int(rate_wpm), 0)
        lib.espeak_SetParameter(ESPEAK_PITCH, int(pitch), 0)
        chunks: list[bytes] = []
        phonemes: list[list] = []
        words: list[list] = []

        def callback(wav, n_samples, events) -> int:
            if n_samples > 0 and wav:
                chunks.append(ctypes.string_at(wav, n_samples * 2))
            i = 0
            while events[i].type != EVENT_LIST_TERMINATED:
                ev = events[i]
                if ev.type == EVENT_PHONEME:
                    name = ev.id.string.decode("utf-8", errors="replace")
                    phonemes.append([name, ev.audio_position, ev.text_position])
                elif ev.type == EVENT_WORD:
                    words.append([ev.text_position, ev.length, ev.audio_position])
                i += 1
            return 0

        c_callback = _CALLBACK(callback)  # kept alive until the synthesis has finished
        lib.espeak_SetSynthCallback(c_callback)
        data = text.encode("utf-8") + b"\0"
        buf = ctypes.create_string_buffer(data, len(data))
        uid = ctypes.c_uint(0)
        err = lib.espeak_Synth(buf, len(data), 0, POS_CHARACTER, 0,
                               ESPEAK_CHARS_UTF8 | ESPEAK_ENDPAUSE, ctypes.byref(uid), None)
        if err != EE_OK:
            raise EspeakError("tool", f"espeak-ng could not synthesize the text (error {err})")
        lib.espeak_Synchronize()
    finally:
        lib.espeak_Terminate()
    audio = b"".join(chunks)
    header = {"ok": True, "rate": sample_rate, "n_samples": len(audio) // 2,
              "phonemes": phonemes, "words": words}
    return header, audio


def reply(request: dict) -> tuple[bytes, int]:
    """The reply to one request (see the module text) and the exit status it stands for."""
    try:
        header, audio = speak(request["text"], request["voice"], request["rate"],
                              request["pitch"], request.get("library"), request.get("data"))
    except EspeakError as exc:
        return _error(exc.kind, str(exc)), 3
    return json.dumps(header).encode("utf-8") + b"\n" + audio, 0


def _error(kind: str, message: str) -> bytes:
    return json.dumps({"ok": False, "kind": kind, "message": message}).encode("utf-8") + b"\n"


def main() -> int:
    """Worker entry point: a JSON request on stdin, the reply on stdout."""
    if sys.argv[1:] == ["--serve"]:
        return serve(sys.stdin.buffer, sys.stdout.buffer)
    data, status = reply(json.loads(sys.stdin.buffer.read().decode("utf-8")))
    out = sys.stdout.buffer
    out.write(data)
    out.flush()
    return status


# --------------------------------------------------------------------------- server


def serve(stdin, stdout) -> int:
    """Answer requests until ``stdin`` ends, each synthesis in a fresh forked process.

    A request is a 4-byte big-endian length and the JSON request; the answer an 8-byte
    big-endian length and the reply of :func:`reply`. This process never initializes
    espeak-ng or synthesizes: each request is answered by a child forked from it, whose
    espeak-ng state is therefore that of a new process (the same audio as ``main``'s,
    which a test checks), while the interpreter start and the library load are paid once
    (a synthesis costs about 12 ms of CPU instead of about 40 ms). POSIX only (fork). A
    request that is not a JSON object gets an error reply.
    """
    while True:
        size = _read_exact(stdin, 4)
        body = None if size is None else _read_exact(stdin, int.from_bytes(size, "big"))
        if body is None:
            return 0
        try:
            request = json.loads(body.decode("utf-8"))
            _preload(request.get("library"))
        except (UnicodeDecodeError, ValueError, AttributeError) as exc:
            answer = _error("tool", f"espeak-ng worker: a bad request ({exc})")
        else:
            answer = _in_fresh_process(request)
        stdout.write(len(answer).to_bytes(8, "big") + answer)
        stdout.flush()


def _read_exact(stream, n: int) -> bytes | None:
    """``n`` bytes from ``stream``, or ``None`` at its end."""
    data = b""
    while len(data) < n:
        chunk = stream.read(n - len(data))
        if not chunk:
            return None
        data += chunk
    return data


_LOADED: dict[str, object] = {}


def _preload(library: str | None) -> None:
    """Map the shared library into the server once, so that each child finds it loaded
    (loading is not initializing: the library's state is untouched until a child calls
    ``espeak_Initialize``). A library that fails to load is left to the child to report."""
    if library and library not in _LOADED:
        with contextlib.suppress(OSError):
            _LOADED[library] = ctypes.CDLL(library)


def _in_fresh_process(request: dict) -> bytes:
    """The reply to ``request``, made in a child process forked for it."""
    read_end, write_end = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: answer, never return into the server's loop
        try:
            os.close(read_end)
            try:
                data, _ = reply(request)
            except BaseException as exc:  # anything: reported to the caller
                data = _error("tool", f"espeak-ng worker failed: {type(exc).__name__}: {exc}")
            with os.fdopen(write_end, "wb") as pipe:
                pipe.write(data)
        finally:
            os._exit(0)
    os.close(write_end)
    with os.fdopen(read_end, "rb") as pipe:
        data = pipe.read()
    _, status = os.waitpid(pid, 0)
    if status != 0 or b"\n" not in data:
        return _error("tool", f"espeak-ng crashed while synthesizing (wait status {status})")
    return data


if __name__ == "__main__":
    sys.exit(main())
