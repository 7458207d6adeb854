"""Write an utterance's talking head as an animated glTF (``.glb`` or ``.gltf``) with its audio.

The file holds the head with one morph target per articulatory channel
(:mod:`festvis.export.gltf`), one animation of the morph weights per coarticulation model
(a key at every video frame ``k / fps``, linear interpolation, so the weights between two
frames are what the linear model gives there), the texture, and under
``extras["festvis"]`` the timing: frame rate, frame count, duration, the phone segments,
and the sound file written beside it (same stem), which starts at time 0 of the animation.

Every file (the ``.bin`` of a ``.gltf``, the sound, the glTF itself) is written to a
temporary name and renamed into place (:func:`festvis.fileio.atomic_path`); a failure
leaves none of them.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import UsageError
from ..fileio import atomic_path, check_companion, check_input_file
from .gltf import Track, build_gltf, glb_bytes, head_mesh
from .keys import interpolation_error_mm, reduce_keys

FORMATS = (".glb", ".gltf")


@dataclass(frozen=True)
class ExportResult:
    """What :func:`write_animated_head` wrote.

    Attributes
    ----------
    path
        The glTF file.
    companions
        Files written beside it (the ``.bin`` of a ``.gltf``, the sound).
    n_frames
        Video frames per animation.
    keys
        Keys of each animation (fewer than ``n_frames`` with an error bound).
    animations
        Their names (the coarticulation models).
    """

    path: Path
    companions: tuple[Path, ...]
    n_frames: int
    animations: tuple[str, ...]
    keys: tuple[int, ...] = ()


def check_output(path: str | os.PathLike[str]) -> Path:
    """``path`` as a Path, or UsageError when its suffix is not ``.glb``/``.gltf``."""
    out = Path(path)
    if out.suffix.lower() not in FORMATS:
        raise UsageError(f"{out}: an animated head is written as .glb or .gltf")
    return out


def timing_extras(curves_list: Sequence, audio_name: str | None,
                  audio_source: str = "", keys: Sequence[dict[str, Any]] | None = None
                  ) -> dict[str, Any]:
    """The ``extras["festvis"]`` of the file: timing, audio, segments, models."""
    first = curves_list[0]
    utt = first.utterance
    return {
        "format": "festvis-animation",
        "version": 1,
        "fps": float(first.fps),
        "n_frames": int(first.n_frames),
        "duration_s": float(utt.duration),
        "frame_time": "frame k shows time k / fps (s)",
        "units": "metres (festvis's cm x 0.01); +y up, +z out of the face, +x speaker's left",
        "weights": "morph weights are the articulatory parameters alpha (unbounded), then "
                   "the tongue channels in mm where the head has a tongue rig",
        "audio": None if audio_name is None else {"uri": audio_name, "start_s": 0.0,
                                                  "source": audio_source},
        "source": str(utt.source) if utt.source is not None else None,
        "animations": [{"name": c.coarticulation, "coarticulation": c.coarticulation,
                        "viseme_map": c.viseme_map, "params": _plain(c.params),
                        **(keys[i] if keys else {})}
                       for i, c in enumerate(curves_list)],
        "segments": [{"label": s.label, "phone": s.phone, "start": float(s.start),
                      "end": float(s.end)} for s in utt.segments],
    }


def _plain(value: Any) -> Any:
    """JSON-safe copy (numbers, strings, lists, dicts; anything else as text)."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, (bool, int, float, str)) or value is None:
        return value
    if isinstance(value, np.generic):
        return value.item()
    return str(value)


def animated_document(model, curves_list: Sequence, *, audio_name: str | None = None,
                      audio_source: str = "", max_error_mm: float | None = None
                      ) -> tuple[dict[str, Any], bytes]:
    """The glTF document and buffer of ``curves_list`` (one animation each) on ``model``.

    ``max_error_mm``: key only the frames needed for every video frame to be within this
    many mm of festvis's vertices (:func:`festvis.export.keys.reduce_keys`); ``None`` keys
    every frame. Each animation's ``extras`` entry says how many keys it has and the
    largest error measured at the frames.
    """
    if not curves_list:
        raise UsageError("nothing to export: no curves")
    fps = {float(c.fps) for c in curves_list}
    frames = {int(c.n_frames) for c in curves_list}
    if len(fps) > 1 or len(frames) > 1:
        raise UsageError("the animations of one file need the same frame rate and length")
    names = [c.coarticulation for c in curves_list]
    if len(set(names)) != len(names):
        raise UsageError(f"coarticulation models named twice: {', '.join(names)}")
    if max_error_mm is not None and not 0 < max_error_mm <= 10:
        raise UsageError(f"--max-error {max_error_mm:g}: expected more than 0 and at most 10 mm")
    mesh = head_mesh(model)
    tracks, keys = [], []
    for c in curves_list:
        times = np.asarray(c.times, dtype=float)
        alpha = np.asarray(c.channels(model), dtype=float)[:, :len(mesh.channels)]
        if max_error_mm is None:
            tracks.append(Track(c.coarticulation, times, alpha))
            keys.append({"keys": len(times), "keyed": "every video frame",
                         "max_error_mm": 0.0})
            continue
        keep = reduce_keys(times, alpha, mesh.targets, max_error_mm)
        err = interpolation_error_mm(times, alpha, keep, mesh.targets)
        tracks.append(Track(c.coarticulation, times[keep], alpha[keep]))
        keys.append({"keys": len(keep),
                     "keyed": f"frames needed for {max_error_mm:g} mm at every video frame",
                     "max_error_bound_mm": float(max_error_mm),
                     "max_error_mm": round(float(err.max()), 6)})
    return build_gltf(mesh, tracks, extras=timing_extras(curves_list, audio_name, audio_source,
                                                         keys))


def write_animated_head(path: str | os.PathLike[str], model, curves_list: Sequence, *,
                        audio: str | os.PathLike[str] | None = None,
                        audio_source: str = "", force: bool = False,
                        max_error_mm: float | None = None) -> ExportResult:
    """Write the animated head to ``path`` (``.glb`` or ``.gltf``) and the sound beside it.

    Parameters
    ----------
    path
        The glTF file. A ``.gltf`` gets its buffer in ``<stem>.bin`` beside it.
    model
        The articulatory model the curves were computed with.
    curves_list
        One :class:`festvis.curves.Curves` per coarticulation model (same frames).
    audio
        A sound file to copy beside the glTF as ``<stem><its suffix>`` (named in the
        extras), or ``None``.
    audio_source
        Where the sound comes from, recorded in the extras.
    force
        Replace companions (sound, ``.bin``) that already exist; without it an existing
        one is an OutputError before anything is written
        (:func:`festvis.fileio.check_companion`). A sound that already is the companion
        (``talk.wav`` beside ``talk.TextGrid``, exported to ``talk.glb``) is left as it is.
    max_error_mm
        Key fewer frames, within this bound (see :func:`animated_document`).
    """
    out = check_output(path)
    sound = None
    if audio is not None:
        audio = Path(audio)
        sound = out.with_name(out.stem + (audio.suffix.lower() or ".wav"))
    doc, binary = animated_document(model, curves_list,
                                    audio_name=None if sound is None else sound.name,
                                    audio_source=audio_source, max_error_mm=max_error_mm)
    companions: list[Path] = []
    same = False
    if sound is not None:
        check_input_file(audio, "audio", "sound file")
        same = sound.exists() and os.path.samefile(sound, audio)
        if not same:
            check_companion(sound, out, force)
    bin_path = out.with_name(out.stem + ".bin")
    if out.suffix.lower() == ".gltf":
        check_companion(bin_path, out, force)
    with contextlib.ExitStack() as stack:
        if sound is not None:
            if not same:
                shutil.copyfile(audio, stack.enter_context(atomic_path(sound)))
            companions.append(sound)
        if out.suffix.lower() == ".gltf":
            doc["buffers"][0]["uri"] = bin_path.name
            stack.enter_context(atomic_path(bin_path)).write_bytes(binary)
            companions.append(bin_path)
            text = json.dumps(doc, indent=1) + "\n"
            stack.enter_context(atomic_path(out)).write_text(text, encoding="utf-8")
        else:
            stack.enter_context(atomic_path(out)).write_bytes(glb_bytes(doc, binary))
    return ExportResult(out, tuple(companions), int(curves_list[0].n_frames),
                        tuple(c.coarticulation for c in curves_list),
                        tuple(a["keys"] for a in doc["extras"]["festvis"]["animations"]))
