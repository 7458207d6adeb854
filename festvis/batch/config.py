"""Resolving manifest rows into complete, hashable item configurations.

Each row becomes an :class:`ItemConfig`: every value checked and defaulted, every
file it names located and fingerprinted (SHA-256 of its contents), the seed fixed.
The configuration hash (:attr:`ItemConfig.config_hash`) covers everything that
can change the item's output files, including the festvis version, and nothing
else (not the row's line, not pass-through columns, not absolute paths), so moving
a project directory does not force a re-render but editing a TextGrid does.

A row that cannot be resolved becomes a :class:`RowFailure` with the reason; the
other rows go on.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
from dataclasses import asdict, dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

from .. import __version__
from ..fileio import file_problem
from ..options import size_problem, video_size_problem
from .layout import check_id
from .manifest import Manifest, ManifestRow

CONDITIONS = ("av", "v", "a")
NOISE_KINDS = ("none", "white", "speech-shaped", "file")
TTS_ENGINES = ("espeak", "festival")
#: File extensions that make an ``input`` cell a file rather than text.
INPUT_FILE_SUFFIXES = (".lab", ".seg", ".segs", ".utt", ".pho", ".textgrid", ".mlf", ".rec",
                       ".txt", ".json", ".xlabel")
#: Other spellings of the noise kinds (after lower-casing, ``_`` and spaces to ``-``).
NOISE_ALIASES = {"ssn": "speech-shaped", "speechshaped": "speech-shaped",
                 "speech-shaped-noise": "speech-shaped", "white-noise": "white",
                 "": "none", "off": "none", "no": "none"}
SNR_RANGE_DB = (-60.0, 60.0)


@dataclass(frozen=True)
class Defaults:
    """Values for cells a manifest leaves empty (the CLI can change them)."""

    model: str | None = None
    coarticulation: str = "cohen-massaro"
    viseme_map: str = "default"
    view: str = "front"
    size: tuple[int, int] = (640, 480)
    fps: float = 25.0
    condition: str = "av"
    tts: str = "espeak"
    backend: str = "moderngl"
    phoneset: str | None = None
    unknown: str = "error"
    antialias: str | None = None
    blinks: bool = True


@dataclass(frozen=True)
class SpeechSource:
    """Where an item's utterance (segments) and audio come from.

    Attributes
    ----------
    kind
        ``"text"`` (synthesized by ``tts``) or ``"file"`` (a segmentation file).
    text
        The text to synthesize (``kind == "text"``; read from the file for ``.txt``).
    tts
        ``"espeak"``, ``"festival"`` or ``"festival:VOICE"`` for text; ``"mbrola:VOICE"``
        for an MBROLA ``.pho`` file voiced by MBROLA (as ``festvis render --mbrola``).
    voice_path, voice_sha256
        The MBROLA voice file of ``mbrola:VOICE`` and its content hash (part of the
        configuration hash: another voice makes other audio).
    path, written, sha256
        The input file: absolute path, as written in the manifest, content hash.
    audio_path, audio_written, audio_sha256
        The recording for a segmentation input, if any: the ``audio`` cell
        (``audio_written`` as written), or else the sound file the readers find beside
        the input (:func:`festvis.readers.find_audio`; ``audio_written`` is then
        ``None``). Its content hash is part of the configuration hash either way.
    """

    kind: str
    text: str | None = None
    tts: str | None = None
    path: str | None = None
    written: str | None = None
    sha256: str | None = None
    audio_path: str | None = None
    audio_written: str | None = None
    audio_sha256: str | None = None
    voice_path: str | None = None
    voice_sha256: str | None = None

    def params(self) -> dict[str, Any]:
        """The fields that determine the output (no absolute paths)."""
        out: dict[str, Any] = {"kind": self.kind}
        if self.text is not None:
            out["text"] = self.text
            out["tts"] = self.tts
        if self.written is not None:
            out["file"] = self.written
            out["file_sha256"] = self.sha256
        if self.audio_written is not None:
            out["audio"] = self.audio_written
        elif self.audio_path is not None:  # found beside the input: its name, not its path
            out["audio_beside"] = Path(self.audio_path).name
        if self.audio_sha256 is not None:
            out["audio_sha256"] = self.audio_sha256
        if self.voice_sha256 is not None:  # a .pho voiced by MBROLA
            out["tts"] = self.tts
            out["voice_sha256"] = self.voice_sha256
        return out

    @property
    def has_audio(self) -> bool:
        """Whether this source gives audio without looking into the file (TTS or audio cell).

        A segmentation file may still name its own recording; that is found when the
        item is made.
        """
        return self.kind == "text" or self.audio_path is not None or self.voice_path is not None


@dataclass(frozen=True)
class ItemConfig:
    """Everything needed to make one stimulus, resolved and checked.

    Attributes
    ----------
    id
        The item id (a safe relative path inside the output directory).
    line, manifest
        Where the row stands, for messages.
    condition
        ``"av"``, ``"v"`` or ``"a"``.
    video
        Source of the segments that drive the face.
    audio
        Source of the soundtrack (``video`` itself unless ``audio_from``); ``None`` for ``v``.
    audio_from
        The id whose audio is used, if not this row's own.
    model_path, model_written, model_sha256
        Head model file (``None`` for the bundled generic head) and its hash (also
        for the bundled head).
    coarticulation, viseme_map, view
        Names passed to the curves and the renderer (``viseme_map`` as written).
    viseme_map_path, viseme_map_sha256
        The viseme map's file (for a ``.toml`` given as a path) and the hash of its
        contents (also for a shipped map).
    width, height
        Frame size in pixels.
    fps
        Frames per second.
    noise
        ``"none"``, ``"white"``, ``"speech-shaped"`` or ``"file"``.
    noise_path, noise_written, noise_sha256
        The noise file for ``noise == "file"``.
    snr_db
        Signal-to-noise ratio in dB (``None`` without noise).
    seed
        Seed of the noise generator.
    backend
        Renderer backend.
    phoneset, unknown
        Phone set of segmentation inputs (``None``: detected) and what to do with a
        phone it does not know (``"error"`` or ``"warn"``: map it by its features).
    antialias
        The renderer's antialiasing (``"fxaa"``, ``"msaa"``, ``"none"``; ``None``: the
        renderer's default).
    blinks
        Whether the video's eyes blink (:mod:`festvis.render.blinks`, seed 0 as in
        ``festvis render``); ``--no-blinks`` keeps them open, e.g. where blinks would be a
        confound of a perception experiment.
    coarticulation_tables_sha256
        Hash of the shipped coarticulation coefficient tables the model reads
        (``viseme_maps/coarticulation/<model>.toml``, or all of them for a model
        without a table of its name).
    encoder
        Video encoder settings (:mod:`festvis.batch.encoding`).
    version
        festvis version.
    extra
        Pass-through columns (not hashed).
    """

    id: str
    line: int
    manifest: str
    condition: str
    video: SpeechSource
    audio: SpeechSource | None
    audio_from: str | None
    model_path: str | None
    model_written: str | None
    model_sha256: str | None
    coarticulation: str
    viseme_map: str
    viseme_map_path: str | None
    viseme_map_sha256: str | None
    view: str
    width: int
    height: int
    fps: float
    noise: str
    noise_path: str | None
    noise_written: str | None
    noise_sha256: str | None
    snr_db: float | None
    seed: int
    backend: str
    phoneset: str | None = None
    unknown: str = "error"
    antialias: str | None = None
    blinks: bool = True
    coarticulation_tables_sha256: str | None = None
    encoder: dict[str, Any] = field(default_factory=dict, hash=False)
    version: str = __version__
    extra: dict[str, str] = field(default_factory=dict, compare=False, hash=False)

    def params(self) -> dict[str, Any]:
        """The resolved parameters that determine the outputs (what is hashed and reported)."""
        return {
            "id": self.id,
            "condition": self.condition,
            "video": self.video.params(),
            "audio": None if self.audio is None else self.audio.params(),
            "audio_from": self.audio_from,
            "model": self.model_written,
            "model_sha256": self.model_sha256,
            "coarticulation": self.coarticulation,
            "viseme_map": self.viseme_map,
            "viseme_map_sha256": self.viseme_map_sha256,
            "view": self.view,
            "size": [self.width, self.height],
            "fps": self.fps,
            "noise": self.noise,
            "noise_file": self.noise_written,
            "noise_sha256": self.noise_sha256,
            "snr_db": self.snr_db,
            "seed": self.seed,
            "backend": self.backend,
            "phoneset": self.phoneset,
            "unknown": self.unknown,
            "antialias": self.antialias,
            "blinks": self.blinks,
            "coarticulation_tables_sha256": self.coarticulation_tables_sha256,
            "encoder": self.encoder,
            "festvis_version": self.version,
        }

    @cached_property
    def config_hash(self) -> str:
        """SHA-256 (hex) of the canonical JSON of :meth:`params`."""
        text = json.dumps(self.params(), sort_keys=True, separators=(",", ":"),
                          ensure_ascii=True)
        return hashlib.sha256(text.encode("ascii")).hexdigest()

    def to_dict(self) -> dict[str, Any]:
        """All fields as plain JSON-able data (for sending to workers and for records)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ItemConfig:
        """Inverse of :meth:`to_dict`."""
        data = dict(data)
        data["video"] = SpeechSource(**data["video"])
        data["audio"] = None if data["audio"] is None else SpeechSource(**data["audio"])
        return cls(**data)

    @property
    def where(self) -> str:
        """``manifest:line`` of the row, for messages."""
        return f"{self.manifest}:{self.line}"


@dataclass(frozen=True)
class RowFailure:
    """A manifest row that could not be resolved or made."""

    id: str
    line: int
    manifest: str
    reason: str
    extra: dict[str, str] = field(default_factory=dict)

    @property
    def where(self) -> str:
        """``manifest:line`` of the row, for messages."""
        return f"{self.manifest}:{self.line}"


class CellError(Exception):
    """A bad value in one cell (turned into a :class:`RowFailure`)."""


def sha256_file(path: Path) -> str:
    """SHA-256 (hex) of a file's contents, read in 1 MiB blocks."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _tables_sha256(coarticulation: str) -> str | None:
    """One hash over the shipped coarticulation tables that model ``coarticulation`` reads.

    A built-in table model reads the table of its own name
    (``viseme_maps/coarticulation/<name>.toml``): only that file is hashed, so editing
    one table re-makes only the items whose model reads it. For any other model (a
    plug-in might read any shipped table) every table is hashed, names and contents.
    """
    from ..resources import data_dir

    try:
        folder = data_dir("viseme_maps") / "coarticulation"
    except FileNotFoundError:
        return None
    own = folder / f"{coarticulation}.toml"
    paths = [own] if own.is_file() else sorted(folder.glob("*.toml"))
    digest = hashlib.sha256()
    for path in paths:
        digest.update(path.name.encode("utf-8") + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def default_seed(item_id: str) -> int:
    """The seed of an item without one: the first 4 bytes of SHA-256 of its id."""
    return int.from_bytes(hashlib.sha256(item_id.encode("utf-8")).digest()[:4], "big")


class _Resolver:
    """Turns rows into configurations, caching file hashes shared by many rows."""

    def __init__(self, manifest: Manifest, defaults: Defaults, outdir: Path) -> None:
        self.manifest = manifest
        self.defaults = defaults
        self.outdir = outdir
        self.base = manifest.base_dir
        self.name = str(manifest.path)
        self._hashes: dict[Path, str] = {}
        from ..coarticulation import available_models
        from ..render import BACKENDS, VIEWS

        self.coarticulation_models = tuple(available_models())
        self.views = tuple(VIEWS)
        self.backends = tuple(BACKENDS)
        from ..render import animate

        self.antialias_modes = tuple(getattr(animate, "ANTIALIAS", ()))
        from ..resources import available

        self.phonesets = tuple(available("lexicon"))
        from .encoding import encoder_description

        self.encoder = encoder_description()
        self._tables: dict[str, str | None] = {}

    def tables_sha(self, coarticulation: str) -> str | None:
        """:func:`_tables_sha256` of ``coarticulation``, computed once per batch."""
        if coarticulation not in self._tables:
            self._tables[coarticulation] = _tables_sha256(coarticulation)
        return self._tables[coarticulation]

    # -- cells ---------------------------------------------------------------------------

    def file(self, column: str, written: str, suffixes: tuple[str, ...] = ()) -> tuple[Path, str]:
        path = Path(written).expanduser()
        if not path.is_absolute():
            path = self.base / path
        what = file_problem(path)
        if what is not None:
            raise CellError(f"column {column!r}: {written!r}: {what} (relative paths are "
                            f"relative to the manifest's folder {self.base})")
        if suffixes and path.suffix.lower() not in suffixes:
            raise CellError(f"column {column!r}: {written!r}: expected a "
                            f"{'/'.join(suffixes)} file")
        path = path.resolve()
        return path, self.digest(path)

    def digest(self, path: Path) -> str:
        """SHA-256 of the (resolved) file ``path``, computed once per batch."""
        if path not in self._hashes:
            self._hashes[path] = sha256_file(path)
        return self._hashes[path]

    def bundled_model_sha(self) -> str | None:
        """Hash of the bundled generic head (so that a new head makes items stale)."""
        from ..resources import asset_path

        path = asset_path("generic_head.npz").resolve()
        if path not in self._hashes:
            try:
                self._hashes[path] = sha256_file(path)
            except OSError:  # missing: loading the model will say so, per item
                return None
        return self._hashes[path]

    @staticmethod
    def choice(column: str, value: Any, allowed: tuple[str, ...]) -> str:
        text = str(value).strip().lower()
        if text not in allowed:
            raise CellError(f"column {column!r}: {value!r} is not one of {', '.join(allowed)}")
        return text

    @staticmethod
    def float_cell(column: str, value: Any, unit: str) -> float:
        """A cell as a float (``2,5`` and a minus sign as spreadsheets write them)."""
        if isinstance(value, bool):
            raise CellError(f"column {column!r}: expected a number ({unit}), got {value!r}")
        try:
            return float(str(value).strip().replace(",", ".").replace("\u2212", "-")) \
                if isinstance(value, str) else float(value)
        except (TypeError, ValueError):
            raise CellError(f"column {column!r}: expected a number ({unit}), "
                            f"got {value!r}") from None

    @staticmethod
    def number(column: str, value: Any, low: float, high: float, unit: str) -> float:
        number = _Resolver.float_cell(column, value, unit)
        if not math.isfinite(number) or not low <= number <= high:
            raise CellError(f"column {column!r}: {value!r} is outside {low:g} to {high:g} {unit}")
        return number

    @staticmethod
    def size(value: Any) -> tuple[int, int]:
        """The one frame-size rule, and even sides (every item is an H.264 video)."""
        if isinstance(value, list | tuple) and len(value) == 2 and all(
                isinstance(v, str) and v.strip().isdigit() for v in value):
            value = tuple(int(v) for v in value)
        size, problem = size_problem(value)
        if size is None:
            raise CellError(f"column 'size': {problem}")
        odd = video_size_problem(size)
        if odd is not None:
            raise CellError(f"column 'size': {odd}")
        return size

    @staticmethod
    def fps(value: Any) -> float:
        """The one frame-rate rule (:func:`festvis.frames.check_fps`), for column ``fps``."""
        from ..errors import UsageError
        from ..options import CurveOptions

        number = _Resolver.float_cell("fps", value, "frames/s")
        try:
            return CurveOptions.from_row({"fps": number}).fps
        except UsageError as exc:
            raise CellError(str(exc)) from None

    @staticmethod
    def seed(value: Any) -> int:
        text = str(value).strip()
        if isinstance(value, float) and value.is_integer():
            text = str(int(value))
        if not re.fullmatch(r"\d+", text) or int(text) >= 2**32:
            raise CellError(f"column 'seed': expected a whole number from 0 to 2^32-1, "
                            f"got {value!r}")
        return int(text)

    def tts(self, value: Any) -> str:
        text = str(value).strip()
        engine, _, voice = text.partition(":")
        engine = engine.lower()
        if engine == "mbrola":
            if not voice.strip():
                raise CellError(f"column 'tts': {value!r}: name the MBROLA voice, e.g. "
                                "mbrola:de1, or the path of a voice file")
            return f"mbrola:{voice.strip()}"
        if engine not in TTS_ENGINES or (voice and engine != "festival") or (
            voice and not re.fullmatch(r"[A-Za-z0-9_\-]+", voice)
        ):
            raise CellError(f"column 'tts': {value!r} is not espeak, festival, festival:VOICE "
                            "or mbrola:VOICE")
        return engine if not voice else f"festival:{voice}"

    def mbrola_voice(self, tts: str) -> tuple[str, str]:
        """The voice file of ``mbrola:VOICE`` and its hash, checked before any work.

        VOICE is an installed voice's name (``de1``) or the path of a voice file or folder
        (relative to the manifest's folder). A missing MBROLA program or voice is the
        error :mod:`festvis.tts.mbrola` gives ``festvis render --mbrola``.
        """
        from ..errors import ToolError
        from ..tts import mbrola

        voice = tts.partition(":")[2]
        looks_like_path = ("/" in voice or os.sep in voice
                           or file_problem(self.base / voice) in (None, "is a directory"))
        if looks_like_path and not Path(voice).expanduser().is_absolute():
            voice = str(self.base / voice)
        try:
            mbrola.mbrola_program()
            database = mbrola.find_voice(voice)
            mbrola.check_voice_database(database)
        except ToolError as exc:
            raise CellError(f"column 'tts': {exc}") from None
        database = database.resolve()
        return str(database), self.digest(database)

    def source(self, values: dict[str, Any]) -> SpeechSource:
        """The row's speech: text for a TTS, or a file (segmentation, ``.txt``, ``.pho``)."""
        raw = str(values["input"]).strip() if "input" in values else ""
        if not raw:
            raise CellError("column 'input' is empty (expected text or a file)")
        tts = self.tts(values.get("tts", self.defaults.tts))
        forced = None
        for prefix in ("text:", "file:"):
            if raw.lower().startswith(prefix):
                forced, raw = prefix[:-1], raw[len(prefix):].strip()
        looks_like_file = (Path(raw).suffix.lower() in INPUT_FILE_SUFFIXES
                           or ("/" in raw and not re.search(r"\s", raw)))
        audio = values.get("audio")
        if forced == "text" or (forced is None and not looks_like_file):
            return self._text_source(raw, tts, audio)
        path, digest = self.file("input", raw)
        if tts.startswith("mbrola:"):
            return self._mbrola_source(path, raw, digest, tts, audio)
        if path.suffix.lower() == ".txt":
            return self._txt_source(path, raw, digest, tts, audio)
        audio_path, audio_digest = self._file_audio(path, audio)
        return SpeechSource(kind="file", path=str(path), written=raw, sha256=digest,
                            audio_path=audio_path,
                            audio_written=None if audio is None else str(audio),
                            audio_sha256=audio_digest)

    @staticmethod
    def _text_source(raw: str, tts: str, audio: Any) -> SpeechSource:
        if tts.startswith("mbrola:"):
            raise CellError(f"column 'tts': {tts} voices an MBROLA .pho input; a text "
                            "input uses espeak or festival")
        if audio is not None:
            raise CellError("column 'audio' is only for segmentation-file inputs; "
                            "a text input gets its audio from the TTS")
        if not raw:
            raise CellError("column 'input': the text is empty")
        return SpeechSource(kind="text", text=raw, tts=tts)

    def _mbrola_source(self, path: Path, raw: str, digest: str, tts: str,
                       audio: Any) -> SpeechSource:
        if path.suffix.lower() != ".pho":
            raise CellError(f"column 'tts': {tts} voices an MBROLA .pho input, not "
                            f"{raw!r}")
        if audio is not None:
            raise CellError(f"column 'audio': the row's audio comes from {tts}; give "
                            "one or the other")
        voice_path, voice_digest = self.mbrola_voice(tts)
        return SpeechSource(kind="file", path=str(path), written=raw, sha256=digest,
                            tts=tts, voice_path=voice_path, voice_sha256=voice_digest)

    @staticmethod
    def _txt_source(path: Path, raw: str, digest: str, tts: str, audio: Any) -> SpeechSource:
        if audio is not None:
            raise CellError("column 'audio' is only for segmentation-file inputs; "
                            "a .txt input is synthesized")
        try:
            text = path.read_text(encoding="utf-8-sig").strip()
        except UnicodeDecodeError:
            raise CellError(f"column 'input': {raw!r} is not UTF-8 text") from None
        if not text:
            raise CellError(f"column 'input': {raw!r} is empty")
        return SpeechSource(kind="text", text=" ".join(text.split()), tts=tts,
                            written=raw, sha256=digest, path=str(path))

    def _file_audio(self, path: Path, audio: Any) -> tuple[str | None, str | None]:
        """The recording of a segmentation input and its hash: the audio cell, or the one
        the reader would find beside the input (its bytes decide the soundtrack as much as
        a given audio cell's, so they are hashed the same way)."""
        if audio is not None:
            audio_file, audio_digest = self.file("audio", str(audio), (".wav",))
            return str(audio_file), audio_digest
        from ..readers import find_audio

        beside = find_audio(path)
        if beside is None:
            return None, None
        beside = beside.resolve()
        return str(beside), self.digest(beside)

    def viseme_map(self, value: str) -> tuple[str | None, str | None]:
        """The map's file (``None`` for a shipped map) and the hash of its contents."""
        if value.lower().endswith(".toml") or "/" in value:
            path, digest = self.file("viseme_map", value)
            return str(path), digest
        from ..errors import FestvisError
        from ..resources import data_file

        try:
            return None, sha256_file(data_file("viseme_maps", value))
        except FestvisError as exc:
            raise CellError(f"column 'viseme_map': {exc.message}") from None
        except FileNotFoundError:
            return None, None

    # -- rows ----------------------------------------------------------------------------

    def row(self, row: ManifestRow) -> dict[str, Any]:
        """Resolve one row's own cells (``audio`` is filled in by :func:`resolve_manifest`)."""
        if row.error:
            raise CellError(row.error)
        values = row.values
        d = self.defaults
        condition = self.choice("condition", values.get("condition", d.condition), CONDITIONS)
        video = self.source(values)
        model_written = values.get("head", d.model)
        model_path = model_sha = None
        if model_written is not None:
            path, model_sha = self.file("head", str(model_written))
            model_path, model_written = str(path), str(model_written)
        else:
            model_sha = self.bundled_model_sha()
        vmap = str(values.get("viseme_map", d.viseme_map)).strip()
        vmap_path, vmap_sha = self.viseme_map(vmap)
        width, height = self.size(values.get("size", d.size))
        fps = self.fps(values.get("fps", d.fps))
        noise_cell = str(values.get("noise", "none")).strip()
        noise = noise_cell.lower().replace("_", "-").replace(" ", "-")
        noise = NOISE_ALIASES.get(noise, noise)
        noise_path = noise_written = noise_sha = None
        if noise not in ("none", "white", "speech-shaped"):
            path, noise_sha = self.file("noise", noise_cell, (".wav",))
            noise, noise_path, noise_written = "file", str(path), noise_cell
        snr = values.get("snr_db")
        snr_db = None
        if noise == "none":
            if snr is not None:
                raise CellError(f"column 'snr_db' is {snr!r} but there is no noise; "
                                "give noise (white, speech-shaped or a file) or leave snr_db empty")
        else:
            if snr is None:
                raise CellError(f"noise {noise_cell!r} needs column 'snr_db' (in dB)")
            if condition == "v":
                raise CellError("condition 'v' is a silent video; noise and snr_db do not apply")
            snr_db = self.number("snr_db", snr, *SNR_RANGE_DB, "dB")
        seed = self.seed(values["seed"]) if "seed" in values else default_seed(row.id)
        audio_from = values.get("audio_from")
        if audio_from is not None:
            audio_from = str(audio_from).strip()
            if condition != "av":
                raise CellError(f"column 'audio_from' is for condition av (incongruent "
                                f"audio on a face); this row is condition {condition!r}")
        coarticulation = str(values.get("coarticulation", d.coarticulation)).strip()
        if coarticulation not in self.coarticulation_models:
            raise CellError(f"column 'coarticulation': no model named {coarticulation!r}; "
                            f"available: {', '.join(self.coarticulation_models)}")
        view = str(values.get("view", d.view)).strip().lower().replace("_", "-").replace(" ", "-")
        view = self.choice("view", view, self.views)
        backend = self.choice("backend", d.backend, self.backends)
        if d.phoneset is not None and d.phoneset not in self.phonesets:
            raise CellError(f"no phone set named {d.phoneset!r}; available: "
                            f"{', '.join(self.phonesets)}")
        unknown = self.choice("unknown", d.unknown, ("error", "warn"))
        if d.antialias is not None and d.antialias not in self.antialias_modes:
            raise CellError(f"antialias must be one of {', '.join(self.antialias_modes)}, "
                            f"not {d.antialias!r}")
        return dict(
            id=row.id, line=row.line, manifest=self.name, condition=condition, video=video,
            audio=None, audio_from=audio_from, model_path=model_path,
            model_written=model_written, model_sha256=model_sha,
            coarticulation=coarticulation,
            viseme_map=vmap, viseme_map_path=vmap_path, viseme_map_sha256=vmap_sha,
            view=view, width=width, height=height,
            fps=fps, noise=noise, noise_path=noise_path, noise_written=noise_written,
            noise_sha256=noise_sha, snr_db=snr_db, seed=seed, backend=backend,
            phoneset=d.phoneset, unknown=unknown, antialias=d.antialias, blinks=d.blinks,
            encoder=self.encoder,
            coarticulation_tables_sha256=self.tables_sha(coarticulation),
            extra=dict(row.extra),
        )


def check_defaults(defaults: Defaults, base: Path | None = None) -> None:
    """Refuse command-line defaults that would fail every row, before any row is tried.

    Raises
    ------
    UsageError
        Naming the option and what it accepts.
    """
    from ..errors import UsageError

    manifest = Manifest(path=(base or Path.cwd()) / "-", format="csv", rows=[], columns=[],
                        extra_columns=[])
    resolver = _Resolver(manifest, defaults, Path.cwd())
    d = defaults
    checks = [
        ("--condition", lambda: resolver.choice("condition", d.condition, CONDITIONS)),
        ("--tts", lambda: resolver.tts(d.tts)),
        ("--size", lambda: resolver.size(d.size)),
        ("--fps", lambda: resolver.fps(d.fps)),
        ("--view", lambda: resolver.choice("view", d.view, resolver.views)),
        ("--backend", lambda: resolver.choice("backend", d.backend, resolver.backends)),
        ("--unknown", lambda: resolver.choice("unknown", d.unknown, ("error", "warn"))),
        ("--map", lambda: resolver.viseme_map(d.viseme_map)),
    ]
    if d.model is not None and (problem := file_problem(d.model)) is not None:
        raise UsageError(f"--head: {problem}", file=d.model)
    for option, check in checks:
        try:
            check()
        except CellError as exc:
            raise UsageError(f"{option}: {re.sub(r'^column [^:]+: ', '', str(exc))}") from None
    if d.coarticulation not in resolver.coarticulation_models:
        raise UsageError(f"--coarticulation: no model named {d.coarticulation!r}; available: "
                         f"{', '.join(resolver.coarticulation_models)}")
    if d.phoneset is not None and d.phoneset not in resolver.phonesets:
        raise UsageError(f"--phoneset: no phone set named {d.phoneset!r}; available: "
                         f"{', '.join(resolver.phonesets)}")
    if d.antialias is not None and d.antialias not in resolver.antialias_modes:
        raise UsageError(f"--antialias: expected one of {', '.join(resolver.antialias_modes)}, "
                         f"got {d.antialias!r}")


def resolve_manifest(manifest: Manifest, outdir: Path,
                     defaults: Defaults | None = None) -> list[ItemConfig | RowFailure]:
    """Resolve every row of ``manifest`` into an item configuration or a failure.

    Parameters
    ----------
    manifest
        The rows as read by :func:`festvis.batch.manifest.read_manifest`.
    outdir
        The output directory (ids are checked against it).
    defaults
        Values for empty cells.

    Returns
    -------
    list
        One entry per row, in manifest order: :class:`ItemConfig`, or
        :class:`RowFailure` naming the row's line and what is wrong (a bad cell, an id
        that escapes ``outdir`` or repeats another row's id, an ``audio_from`` that
        names no valid row).
    """
    resolver = _Resolver(manifest, defaults or Defaults(), outdir)
    name = str(manifest.path)
    parsed: list[dict[str, Any] | RowFailure] = []
    first_line: dict[str, int] = {}
    for row in manifest.rows:
        item_id = row.id
        reason = row.error or check_id(item_id, outdir)
        if reason is None:
            key = item_id.casefold()
            if key in first_line:
                reason = (f"id {item_id!r} is already used at line {first_line[key]} "
                          "(ids must be unique, ignoring case)")
            else:
                first_line[key] = row.line
        if reason is None:
            try:
                parsed.append(resolver.row(row))
                continue
            except CellError as exc:
                reason = str(exc)
        parsed.append(RowFailure(id=item_id, line=row.line, manifest=name, reason=reason,
                                 extra=dict(row.extra)))
    by_id = {p["id"]: p for p in parsed if isinstance(p, dict)}
    failed = {p.id: p for p in parsed if isinstance(p, RowFailure)}
    out: list[ItemConfig | RowFailure] = []
    for entry in parsed:
        if isinstance(entry, RowFailure):
            out.append(entry)
            continue
        reason = None
        if entry["condition"] != "v":
            source_id = entry["audio_from"] or entry["id"]
            if source_id not in by_id:
                if source_id in failed:
                    reason = (f"audio_from {source_id!r}: that row (line "
                              f"{failed[source_id].line}) is invalid")
                else:
                    reason = f"audio_from {source_id!r}: no row has that id"
            else:
                entry["audio"] = by_id[source_id]["video"]
        if reason is None:
            out.append(ItemConfig(**entry))
        else:
            out.append(RowFailure(id=entry["id"], line=entry["line"], manifest=name,
                                  reason=reason, extra=entry["extra"]))
    return out
