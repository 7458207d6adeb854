"""Writing a comparison report directory.

Layout of ``REPORT_DIR``::

    index.html              the page: video, plots, tables (works offline)
    report.json             every figure at full precision (and the settings)
    summary.csv             the per-model summary: metric, unit, one column per model
    events.csv              every event measure of every model (one row each)
    agreement.csv           RMSE and correlation with the reference (with --reference)
    measures.md             the tables in Markdown
    curves/<model>.csv      each model's curves, as 'festvis curves' writes them
    plots/parameters.png    the six parameters over time (also .svg)
    plots/measures.png      the geometric measures over time (also .svg)
    compare.mp4             the side-by-side video (unless --no-video)

The directory is written at once (:func:`festvis.compare.outdir.atomic_directory`).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
import shutil
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .analysis import PLOT_MEASURES
from .beside import Beside
from .comparison import Comparison
from .html import Figure, Page, render_page
from .outdir import atomic_directory
from .plots import KeyFrame, Series, Span, Wave, plot_series
from .reference import PARAMS
from .table import (
    agreement_csv,
    agreement_table,
    event_tables,
    events_csv,
    summary,
    summary_csv,
    summary_table,
    to_markdown,
)

if TYPE_CHECKING:
    from .video import VideoProcess

MARKER = "report.json"
VIDEO_NAME = "compare.mp4"
#: What the plotting process imports before it gets its job.
PLOT_MODULES = ("matplotlib.figure", "matplotlib.backends.backend_agg",
                "matplotlib.backends.backend_svg", "festvis.compare.report")


def safe_name(label: str) -> str:
    """A file name for a model label (``cohen-massaro@fit`` -> ``cohen-massaro@fit``)."""
    return re.sub(r"[^A-Za-z0-9._@-]+", "_", label).strip("._") or "model"


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, Path):
        return str(x)
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.floating, float)):
        return None if math.isnan(float(x)) else float(x)
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


def report_json(comp: Comparison, files: list[str]) -> str:
    """Every figure of the comparison as JSON (NaN written as null)."""
    utt = comp.utterance
    metrics = summary([r.result for r in comp.runs])
    doc = {
        "festvis_report": "compare",
        "input": utt.source, "format": utt.format, "phoneset": utt.phoneset,
        "duration_s": utt.duration, "fps": comp.fps, "analysis_fps": comp.analysis_fps,
        "viseme_map": comp.viseme_map,
        "head": comp.head.metadata.get("source", ""),
        "head_synthetic": bool(getattr(comp.head, "synthetic", False)),
        "thresholds": asdict(comp.thresholds),
        "reference": None if comp.reference is None else comp.reference.source,
        "models": [{"label": r.label, "name": r.spec.name, "params": r.spec.params,
                    "params_file": r.spec.params_file} for r in comp.runs],
        "segments": [{"label": s.label, "phone": s.phone, "start": s.start, "end": s.end}
                     for s in utt.segments],
        "summary": [{"metric": m.metric, "unit": m.unit, "description": m.description,
                     "values": m.values} for m in metrics],
        "results": {r.label: {
            "events": [asdict(e) for e in r.result.events],
            "param_excess": [asdict(e) for e in r.result.param_excess],
            "measure_excess": [asdict(e) for e in r.result.measure_excess],
            "param_smoothness": [asdict(e) for e in r.result.param_smoothness],
            "measure_smoothness": [asdict(e) for e in r.result.measure_smoothness],
            "tongue_smoothness": [asdict(e) for e in r.result.tongue_smoothness],
            "agreement": [asdict(a) for a in r.result.agreement],
        } for r in comp.runs},
        "notes": comp.notes,
        "files": files,
    }
    return json.dumps(_jsonable(doc), indent=1, ensure_ascii=False, allow_nan=False) + "\n"


def _plot_specs(comp: Comparison, plot_dir: Path, sound=None) -> tuple[list, list[Figure]]:
    """The two plots' :func:`plot_series` arguments (plain data), and their page figures."""
    from ..model.measures import measure_alpha

    utt = comp.utterance
    spans = [Span(s.phone or s.label, s.start, s.end, s.is_pause) for s in utt.segments]
    keyframes_p, keyframes_m = [], []
    for t in comp.targets:
        m = {k: float(v) for k, v in measure_alpha(comp.head, np.asarray(t.alpha)).items()}
        for knot in sorted({t.time, t.end}):
            keyframes_p.append(KeyFrame(knot, t.label,
                                        {p: float(t.alpha[k]) for k, p in enumerate(PARAMS)}))
            keyframes_m.append(KeyFrame(knot, t.label, m))
    ref = comp.reference
    ref_series = None if ref is None else Series("reference", ref.times, ref.columns)
    p_series = [Series(r.label, r.curves.times,
                       {p: r.curves.alpha[:, k] for k, p in enumerate(PARAMS)})
                for r in comp.runs]
    m_series = [Series(r.label, r.curves.times, r.measures) for r in comp.runs]
    title = Path(str(utt.source or "utterance")).name
    wave = None
    if sound is not None:
        from ..wav import read_mono

        wave = Wave(*read_mono(sound))
    specs = [
        ((plot_dir / "parameters", PARAMS, p_series, spans),
         {"keyframes": keyframes_p, "reference": ref_series,
          "title": f"{title}: articulatory parameters", "wave": wave}),
        ((plot_dir / "measures", PLOT_MEASURES, m_series, spans),
         {"keyframes": keyframes_m, "reference": ref_series,
          "units": {m: "mm" for m in PLOT_MEASURES}, "title": f"{title}: geometric measures",
          "wave": wave}),
    ]
    return specs, [
        Figure("plots/parameters.svg", "The six articulatory parameters of every model, with "
               "the key frames (circles) and the phone segmentation"
               + (", under the waveform of the recording." if sound is not None else "."),
               [("PNG", "plots/parameters.png"), ("SVG", "plots/parameters.svg")]),
        Figure("plots/measures.svg", "Lip aperture, lip width, lip protrusion, jaw opening "
               "and lower-lip to upper-teeth distance (mm) of every model, with the targets' "
               "values at the key frames.",
               [("PNG", "plots/measures.png"), ("SVG", "plots/measures.svg")]),
    ]


def draw_plots(specs: list) -> None:
    """Draw and write every plot of :func:`_plot_specs` (run beside the video)."""
    for args, kwargs in specs:
        plot_series(*args, **kwargs)


def write_report(comp: Comparison, out_dir: str | os.PathLike[str], *, video: bool = True,
                 cell: tuple[int, int] = (640, 480), audio: str | os.PathLike[str] | None = None,
                 backend: str = "moderngl", view: str = "front", framing: str = "head",
                 quiet: bool = False, beside: Beside | None = None,
                 video_process: VideoProcess | None = None) -> Path:
    """Write the report directory (see the module docstring); return its path.

    Parameters
    ----------
    video
        Render the side-by-side video (the slow part).
    cell
        (width, height) of each head in the video, px.
    audio
        Sound file for the video (default: the utterance's own, if any).
    beside
        The process to draw the plots in while the video renders, started by the
        caller earlier (``Beside(preload=PLOT_MODULES)``: ``festvis compare`` starts it
        before computing the curves, so that matplotlib imports meanwhile); default: one
        started here with the video, none without (the plots are then drawn here).
    video_process
        The video, rendered by a second process
        (:class:`festvis.compare.video.VideoProcess`, already started with the video
        curves): the plots and the files are drawn and written here meanwhile, then the
        video is waited for and moved into the report. ``festvis compare`` does this;
        ``beside`` is then not used.
    """
    out_dir = Path(out_dir)
    results = [r.result for r in comp.runs]
    labels = comp.labels
    metrics = summary(results)
    tables = [summary_table(metrics, labels)]
    agree = agreement_table(results)
    if agree is not None:
        tables.append(agree)
    tables += event_tables(results)
    sound = audio if audio is not None else comp.utterance.audio
    with atomic_directory(out_dir, MARKER) as tmp:
        files: list[str] = []

        def put(rel: str, text: str) -> None:
            p = tmp / rel
            p.parent.mkdir(parents=True, exist_ok=True)
            p.write_text(text, encoding="utf-8")
            files.append(rel)

        put("summary.csv", summary_csv(metrics, labels))
        put("events.csv", events_csv(results))
        if agree is not None:
            put("agreement.csv", agreement_csv(results))
        from ..curves import curves_csv

        for r in comp.runs:
            put(f"curves/{safe_name(r.label)}.csv", curves_csv(r.curves, comp.head))
        specs, figures = _plot_specs(comp, tmp / "plots", sound)
        files += ["plots/parameters.png", "plots/parameters.svg", "plots/measures.png",
                  "plots/measures.svg"]
        notes = list(comp.notes) + _plots_and_video(
            comp, tmp, specs, sound, video=video, beside=beside, cell=cell, view=view,
            framing=framing, backend=backend, quiet=quiet, video_process=video_process)
        video_src = VIDEO_NAME if video else None
        if video:
            files.append(VIDEO_NAME)
        md_head = [f"# Coarticulation models on {Path(str(comp.utterance.source)).name}", "",
                   *(f"- {k}: {v}" for k, v in _meta(comp)), ""]
        put("measures.md", "\n".join(md_head) + "\n" + "\n".join(to_markdown(t) for t in tables))
        downloads = [("summary (CSV)", "summary.csv"), ("every event measure (CSV)",
                                                        "events.csv")]
        if agree is not None:
            downloads.append(("agreement with the reference (CSV)", "agreement.csv"))
        downloads += [(f"curves of {r.label} (CSV)", f"curves/{safe_name(r.label)}.csv")
                      for r in comp.runs]
        downloads += [("tables (Markdown)", "measures.md"), ("all figures (JSON)", MARKER)]
        page = Page(f"Coarticulation models on {Path(str(comp.utterance.source)).name}",
                    meta=_meta(comp), figures=figures, tables=tables, video=video_src,
                    video_note=_video_note(video, sound), downloads=downloads, notes=notes)
        put("index.html", render_page(page))
        comp.notes[:] = notes
        put(MARKER, report_json(comp, sorted([*files, MARKER])))
    return out_dir


def _plots_and_video(comp: Comparison, tmp: Path, specs: list, sound, *, video: bool,
                     beside: Beside | None, cell: tuple[int, int], view: str, framing: str,
                     backend: str, quiet: bool,
                     video_process: VideoProcess | None = None) -> list[str]:
    """Draw the plots and, with ``video``, render the video into ``tmp``; the video's notes.

    The plots are drawn in a second process while this one renders the video (on two
    cores the two take about as long as the video alone): ``beside``, or one started here.
    With ``video_process`` (rendering already) the plots are drawn here meanwhile, and
    its video is moved into ``tmp``.
    """
    if video and video_process is not None:
        draw_plots(specs)  # here, while the other process renders
        notes = video_process.finish()
        shutil.move(video_process.target, tmp / VIDEO_NAME)
        return list(notes)
    notes: list[str] = []
    with contextlib.ExitStack() as stack:
        if beside is None:
            beside = stack.enter_context(Beside(enabled=video, preload=PLOT_MODULES))
        beside.submit(draw_plots, specs)
        if video:
            from .video import write_side_by_side

            _, notes = write_side_by_side(
                tmp / VIDEO_NAME, comp.head, comp.labels,
                [r.video_curves.channels(comp.head) for r in comp.runs],
                comp.utterance.segments, fps=comp.fps, cell=cell, audio=sound, view=view,
                framing=framing, backend=backend, quiet=quiet)
        beside.wait()
    return list(notes)


def _video_note(video: bool, sound) -> str:
    """What the page says under the video (or instead of it)."""
    if not video:
        return "No video in this report (written with --no-video)."
    return ("One head per model, same frames; the band under the heads names the phone being "
            "spoken. " + ("With the audio of " + Path(str(sound)).name + "."
                          if sound is not None else "No audio (the input has none)."))


def _meta(comp: Comparison) -> list[tuple[str, str]]:
    utt = comp.utterance
    head = comp.head.metadata.get("source", "") or "bundled generic head"
    if getattr(comp.head, "synthetic", False):
        head += " (synthetic)"
    meta = [
        ("input", f"{utt.source} ({utt.format}, phone set {utt.phoneset}, "
                  f"{len(utt.segments)} segments, {utt.duration:.3f} s)"),
        ("models", ", ".join(comp.labels)),
        ("viseme map", comp.viseme_map),
        ("frame rates", f"measures, tables, plots and curves files at {comp.analysis_fps:g} "
                        f"frames/s; video and frame-to-frame steps at {comp.fps:g} frames/s"),
        ("head", head),
        ("criteria", f"lips closed at ≤ {comp.thresholds.closure_mm:g} mm aperture; "
                     f"f/v contact at ≤ {comp.thresholds.contact_mm:g} mm; on target within "
                     f"{comp.thresholds.target_mm:g} mm; at rest within "
                     f"{comp.thresholds.rest_mm:g} mm"),
    ]
    if comp.reference is not None:
        meta.append(("reference", str(comp.reference.source)))
    return meta
