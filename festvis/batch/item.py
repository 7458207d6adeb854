"""Making one stimulus: utterance -> soundtrack (with noise) -> curves -> video -> record.

:func:`make_item` is a plain function of an :class:`~festvis.batch.config.ItemConfig`
and the output directory; it runs the same in the main process, in a process-pool
worker and on a Dask worker. Each item is drawn by one rendering process (no render
helpers): the batch's jobs use the cores, and jobs x helpers would oversubscribe them.
Each output is written atomically; the record goes last. If anything fails, the item's
outputs are removed so that nothing half-made remains, and the error propagates.

Conditions
----------
``av``
    The face articulates the utterance; the soundtrack is its audio (or, with
    ``audio_from``, another row's), with noise where asked.
``v``
    The same face, silent (no audio stream, no WAV).
``a``
    The soundtrack as for ``av`` over a still face at the rest position, for the
    whole length of the utterance.
"""

from __future__ import annotations

import warnings
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..fileio import private_temporary_directory, remove_output
from ..wav import read_mono, write_wav
from .config import ItemConfig, SpeechSource
from .encoding import encoder_settings
from .layout import record_path, video_path, wav_path
from .noise import make_noise, measure_snr, mix_at_snr
from .record import FileEntry, ItemRecord, write_record


def _synthesize(source: SpeechSource, workdir: Path) -> tuple[Any, Path]:
    """Run the TTS named by ``source``; return the utterance and a WAV in ``workdir``."""
    engine, _, voice = (source.tts or "espeak").partition(":")
    number = len(list(workdir.iterdir()))
    if engine == "festival":
        from ..tts.festival import run_festival

        festival_dir = workdir / f"festival-{number}"
        festival_dir.mkdir()
        run = run_festival(source.text or "", festival_dir, voice=voice or None)
        return run.utterance, run.wave
    from .tts_cache import synthesize_cached

    return synthesize_cached(source.text or "", workdir / f"tts-{number}.wav")


def load_source(source: SpeechSource, workdir: Path, phoneset: str | None = None,
                unknown: str = "error") -> tuple[Any, Path | None]:
    """The canonical utterance and audio file (``None`` if it has none) of ``source``.

    ``phoneset`` and ``unknown`` apply to segmentation files (see
    :func:`festvis.phonesets.canonicalize`); TTS output names its own phone set.

    Raises
    ------
    FestvisError
        From the TTS or the readers, naming the file and line.
    """
    from ..phonesets import canonicalize

    if source.kind == "text":
        utt, wav = _synthesize(source, workdir)
        phoneset, unknown = None, "error"
    elif source.voice_path is not None:
        from ..readers import read
        from ..tts import mbrola

        utt = read(source.path)
        if utt.format != "pho":
            raise InputError(f"{source.tts} synthesizes MBROLA .pho input; it was read as "
                             f"{utt.format}", file=source.path)
        number = len(list(workdir.iterdir()))
        wav = mbrola.synthesize(source.path, source.voice_path, workdir / f"mbrola-{number}.wav")
    else:
        from ..readers import read

        utt = read(source.path)
        wav = source.audio_path or utt.audio
        wav = None if wav is None else Path(wav)
    if any(s.phone is None for s in utt.segments):
        utt = canonicalize(utt, phoneset=phoneset, unknown=unknown)
    return utt, wav


def _still(curves: Any, model: Any) -> Any:
    """``curves`` with the face held at the rest position on every frame (the tongue too:
    its rest is zero on every channel)."""
    rest = model.alpha_of("_") if model.has_viseme("_") else np.zeros(curves.alpha.shape[1])
    alpha = np.broadcast_to(np.asarray(rest, dtype=float), curves.alpha.shape).copy()
    return replace(curves, alpha=alpha, tongue=np.zeros_like(np.asarray(curves.tongue)))


def _soundtrack(config: ItemConfig, own_wav: Path | None, workdir: Path,
                outdir: Path) -> tuple[Path, dict[str, Any]]:
    """Write ``ID.wav`` (the item's audio, mixed with noise where asked)."""
    assert config.audio is not None
    own = config.audio == config.video
    audio_file = own_wav if own else load_source(config.audio, workdir, config.phoneset,
                                                 config.unknown)[1]
    if audio_file is None:
        raise InputError(f"condition {config.condition!r} needs audio, but the input has none: "
                         "give an audio column, a text input, or use condition v")
    samples, rate = read_mono(audio_file)
    info: dict[str, Any] = {"sample_rate": rate, "audio_duration_s": len(samples) / rate,
                            "speech_gain": None, "snr_db_measured": None}
    target = wav_path(outdir, config.id)
    if config.noise == "none":
        write_wav(target, samples, rate)
        return target, info
    noise_file = read_mono(config.noise_path) if config.noise == "file" else None
    noise = make_noise(config.noise, samples, rate, config.seed, noise_file)
    assert config.snr_db is not None
    mixture = mix_at_snr(samples, noise, config.snr_db)
    write_wav(target, mixture.mix, rate)
    written, _ = read_mono(target)
    info["speech_gain"] = mixture.gain
    info["snr_db_measured"] = round(measure_snr(mixture.speech, written), 6)
    return target, info


def _look(config: ItemConfig) -> dict:
    """The item's render settings beyond view and size: blinks, and antialiasing if set."""
    look: dict = {"blinks": config.blinks}
    if config.antialias is not None:
        look["antialias"] = config.antialias
    return look


def make_item(config: ItemConfig, outdir: str | Path, *, quiet: bool = True) -> ItemRecord:
    """Make the outputs of one item and its record.

    Parameters
    ----------
    config
        The resolved item.
    outdir
        The batch's output directory.
    quiet
        No progress bar for the frames.

    Returns
    -------
    ItemRecord
        What was written (also stored as ``OUTDIR/ID.item.json``).

    Raises
    ------
    FestvisError
        For a problem with the item's inputs; its outputs are removed.
    """
    from ..api import compute_curves
    from ..model import load_model
    from ..render import TimelineWarning, render_curves

    outdir = Path(outdir)
    remove_output(record_path(outdir, config.id))
    targets = [video_path(outdir, config.id), wav_path(outdir, config.id)]
    try:
        with private_temporary_directory("batch") as tmp:
            workdir = Path(tmp)
            utt, own_wav = load_source(config.video, workdir, config.phoneset, config.unknown)
            utt = replace(utt, audio=None)  # the soundtrack is only ever the one made here
            files: dict[str, FileEntry] = {}
            info: dict[str, Any] = {"sample_rate": None, "audio_duration_s": None,
                                    "speech_gain": None, "snr_db_measured": None}
            wav = None
            if config.condition == "v":
                remove_output(targets[1])
            else:
                wav, info = _soundtrack(config, own_wav, workdir, outdir)
            model = load_model(config.model_path)
            curves = compute_curves(utt, head=model, viseme_map=config.viseme_map_path
                                    or config.viseme_map, coarticulation=config.coarticulation,
                                    fps=config.fps)
            if config.condition == "a":
                curves = _still(curves, model)
            video = targets[0]
            with warnings.catch_warnings():  # a length mismatch goes into the record's notes
                warnings.simplefilter("ignore", TimelineWarning)
                result = render_curves(curves, model, video, audio=wav, view=config.view,
                                       size=(config.width, config.height),
                                       backend=config.backend, encoder=encoder_settings(),
                                       quiet=quiet, processes=1, **_look(config))
            files["video"] = FileEntry.of(outdir, video)
            if wav is not None:
                files["wav"] = FileEntry.of(outdir, wav)
            frames = result.timeline.n_frames
            # notes must not carry paths that differ between runs (records are compared)
            notes = [str(n).replace(str(workdir), "<tmp>").replace(str(outdir), "OUTDIR")
                     for n in [*(getattr(utt, "notes", None) or []), *result.notes]]
            record = ItemRecord(
                id=config.id, config_hash=config.config_hash, params=config.params(),
                files=files, frames=frames, fps=config.fps,
                video_duration_s=round(frames / config.fps, 6),
                audio_duration_s=None if info["audio_duration_s"] is None
                else round(info["audio_duration_s"], 6),
                sample_rate=info["sample_rate"],
                segments_duration_s=round(float(utt.duration), 6),
                speech_gain=info["speech_gain"], snr_db_measured=info["snr_db_measured"],
                festvis_version=config.version, notes=notes,
            )
            write_record(outdir, record)
            return record
    except BaseException:
        for path in targets:
            remove_output(path)  # never an input that happens to bear an output's name
        raise
