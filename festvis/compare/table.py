"""The measure tables of a comparison: per-model summary, per-event and agreement tables.

The tables are built once as plain :class:`Table` objects (a title, a header,
rows of already formatted cells) and written as Markdown here and as HTML by
:mod:`festvis.compare.html`; the CSV files carry the unformatted numbers.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..segments import FIRST_SEGMENT
from .analysis import ModelMeasures
from .metrics import EventResult

DASH = "–"


@dataclass(frozen=True)
class SummaryMetric:
    """One row of the summary table: a metric and its value for every model.

    Attributes
    ----------
    metric
        Machine name (``"bilabial_closed"``, ``"rms_jerk_lip_aperture"``...).
    unit
        ``"mm"``, ``"ms"``, ``"m/s^3"``, ``"%"``, ``""`` or ``"of N"`` for counts.
    description
        What it is, for people.
    values
        Model name -> value (NaN where undefined).
    """

    metric: str
    unit: str
    description: str
    values: dict[str, float]


@dataclass(frozen=True)
class Table:
    """A formatted table: a title, a header and rows of cells (strings)."""

    title: str
    header: list[str]
    rows: list[list[str]]
    note: str = ""
    align: list[str] = field(default_factory=list)  # "l" or "r" per column


def _mean(values: Sequence[float]) -> float:
    v = [x for x in values if not math.isnan(x)]
    return float(np.mean(v)) if v else float("nan")


def _max(values: Sequence[float]) -> float:
    v = [x for x in values if not math.isnan(x)]
    return float(np.max(v)) if v else float("nan")


def _tongue_rows(m: ModelMeasures, count: Callable[[list[EventResult]], float]
                 ) -> list[tuple[str, str, str, float]]:
    """The tongue's rows: tip at the ridge in the alveolars (heads with a tongue rig), and
    the largest step of a tongue channel."""
    alv = m.of_kind("alveolar")
    out = []
    if alv:
        out += [
            ("alveolar_tip_contact", f"of {len(alv)}",
             "alveolars (t d n l s z) in which the tongue tip reaches the ridge", count(alv)),
            ("alveolar_min_tip_gap", "mm", "smallest tip-to-ridge gap in an alveolar (mean)",
             _mean([r.value for r in alv])),
            ("alveolar_tip_contact_in_video", f"of {len(alv)}",
             f"alveolars with the tip at the ridge on a video frame ({m.video_fps:g} fps)",
             float(sum(bool(r.visible) for r in alv))),
        ]
    if m.tongue_smoothness:
        out.append(("max_step_tongue", "mm",
                    f"largest step of a tongue channel between video frames "
                    f"({m.video_fps:g} fps)",
                    max(s.max_step for s in m.tongue_smoothness)))
    return out


def _metric_rows(m: ModelMeasures) -> list[tuple[str, str, str, float]]:
    """(metric, unit, description, value) for one model, in report order."""
    bil, lab = m.of_kind("bilabial"), m.of_kind("labiodental")
    rnd, vow, pau = m.of_kind("rounded_vowel"), m.of_kind("vowel"), m.of_kind("pause")

    def count(rows: list[EventResult]) -> float:
        return float(sum(r.reached for r in rows))

    def reached(rows: list[EventResult], get: Callable[[EventResult], float]) -> list[float]:
        return [get(r) for r in rows if r.reached]

    out = [
        ("bilabial_closed", f"of {len(bil)}", "bilabials in which the lips close", count(bil)),
        ("bilabial_min_aperture", "mm", "smallest lip aperture in a bilabial (mean)",
         _mean([r.value for r in bil])),
        ("bilabial_closure_onset", "ms",
         "closure onset relative to the segment onset (mean over closures)",
         _mean(reached(bil, lambda r: r.onset_ms))),
        ("bilabial_closed_share", "%", "share of the bilabial's duration with the lips closed",
         100 * _mean([r.share for r in bil])),
        ("bilabial_closed_in_video", f"of {len(bil)}",
         f"bilabials with the lips closed on a video frame ({m.video_fps:g} fps)",
         float(sum(bool(r.visible) for r in bil))),
        ("labiodental_contact", f"of {len(lab)}",
         "labiodentals in which the lower lip reaches the upper teeth", count(lab)),
        ("labiodental_min_gap", "mm", "smallest lower-lip to upper-teeth distance (mean)",
         _mean([r.value for r in lab])),
        ("labiodental_contact_onset", "ms",
         "contact onset relative to the segment onset (mean over contacts)",
         _mean(reached(lab, lambda r: r.onset_ms))),
        ("labiodental_contact_in_video", f"of {len(lab)}",
         f"labiodentals with contact on a video frame ({m.video_fps:g} fps)",
         float(sum(bool(r.visible) for r in lab))),
        ("rounding_gestures", f"of {len(rnd)}", "rounded vowels with a rounding gesture",
         count(rnd)),
        ("rounding_lead", "ms",
         "anticipatory rounding: protrusion onset before the vowel onset (mean)",
         _mean([r.value for r in rnd])),
        ("vowels_on_target", f"of {len(vow)}", "vowel targets reached", count(vow)),
        ("vowel_undershoot_mean", "mm", "closest approach to the vowel target (mean)",
         _mean([r.value for r in vow])),
        ("vowel_undershoot_max", "mm", "closest approach to the vowel target (worst)",
         _max([r.value for r in vow])),
        ("overshoot_parameters", "",
         "largest excursion of a parameter beyond the corpus range",
         max((e.max_excess for e in m.param_excess), default=0.0)),
        ("overshoot_measures", "mm", "largest excursion of a measure beyond the corpus range",
         max((e.max_excess for e in m.measure_excess), default=0.0)),
        ("frames_outside_range", "%", "frames with some parameter beyond the corpus range",
         100 * max((e.share_outside for e in m.param_excess), default=0.0)),
    ]
    for s in m.measure_smoothness:
        short = s.name.removesuffix("_mm")
        out.append((f"rms_jerk_{short}", "m/s^3", f"RMS jerk of {short.replace('_', ' ')}",
                    s.rms_jerk / 1000.0))
    for s in m.measure_smoothness:
        short = s.name.removesuffix("_mm")
        out.append((f"max_step_{short}", "mm",
                    f"largest step of {short.replace('_', ' ')} between video frames "
                    f"({s.step_fps:g} fps)", s.max_step))
    out.append(("max_step_parameters", "",
                f"largest step of a parameter between video frames ({m.video_fps:g} fps)",
                max((s.max_step for s in m.param_smoothness), default=0.0)))
    out += _tongue_rows(m, count)
    out += [
        ("pauses_at_rest", f"of {len(pau)}", "pauses in which the face comes to rest",
         count(pau)),
        ("pause_rest_distance", "mm", "closest approach to the rest position in a pause (mean)",
         _mean([r.value for r in pau])),
        ("pause_rest_share", "%", "share of pause time at rest",
         100 * _mean([r.share for r in pau])),
    ]
    return out


def summary(models: Sequence[ModelMeasures]) -> list[SummaryMetric]:
    """The summary metrics, one per row, with every model's value."""
    per_model = [_metric_rows(m) for m in models]
    out = []
    for k, (metric, unit, desc, _) in enumerate(per_model[0] if per_model else []):
        out.append(SummaryMetric(metric, unit, desc,
                                 {m.model: rows[k][3] for m, rows in zip(models, per_model,
                                                                        strict=True)}))
    return out


def fmt(value: float, unit: str = "") -> str:
    """Format a number for people: a dash for NaN, precision by unit."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return DASH
    if unit.startswith("of "):
        return f"{value:.0f}"
    if unit in ("ms", "%"):
        return f"{value:.0f}" if abs(value) >= 10 else f"{value:.1f}"
    return f"{value:.2f}" if abs(value) < 100 else f"{value:.0f}"


def num(value: float | bool | int | None) -> str:
    """Format a number for CSV: full precision (``%.6g``), empty for NaN/None."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, int):
        return str(value)
    if math.isnan(value):
        return ""
    return f"{value:.6g}"


def summary_table(metrics: Sequence[SummaryMetric], models: Sequence[str]) -> Table:
    """The summary as a table: metrics down, models across."""
    rows = [[m.description, m.unit, *(fmt(m.values[name], m.unit) for name in models)]
            for m in metrics]
    return Table("Summary", ["measure", "unit", *models], rows,
                 align=["l", "l", *("r" for _ in models)])


_EVENT_TITLES = {
    "bilabial": ("Bilabial closure", "smallest lip aperture (mm); ✓ closed; closure onset "
                 "(ms from the segment onset)"),
    "labiodental": ("Labiodental contact", "smallest lower-lip to upper-teeth distance (mm); "
                    "✓ contact; contact onset (ms from the segment onset)"),
    "rounded_vowel": ("Anticipatory rounding", "lead of the protrusion onset before the vowel "
                      "onset (ms); – no rounding gesture"),
    "vowel": ("Vowel targets", "closest approach to the viseme target (mm, distance in "
              "aperture, width, protrusion, jaw opening); ✓ within tolerance"),
    "pause": ("Rest in pauses", "closest approach to the rest position (mm); ✓ at rest; "
              "share of the pause at rest"),
}


def _cell(r: EventResult) -> str:
    if r.kind == "rounded_vowel":
        return fmt(r.value, "ms")
    mark = "✓" if r.reached else "✗"
    text = f"{fmt(r.value, 'mm')} {mark}"
    if r.kind in ("bilabial", "labiodental") and r.reached:
        text += f" ({fmt(r.onset_ms, 'ms')} ms)"
    if r.kind == "pause":
        text += f" ({fmt(100 * r.share, '%')} %)"
    return text


def event_tables(models: Sequence[ModelMeasures]) -> list[Table]:
    """One table per event kind: events down, models across."""
    tables = []
    if not models:
        return tables
    for kind, (title, note) in _EVENT_TITLES.items():
        first = models[0].of_kind(kind)
        if not first:
            continue
        per = [m.of_kind(kind) for m in models]
        rows = []
        for j, r in enumerate(first):
            rows.append([str(r.index + FIRST_SEGMENT), r.phone, f"{r.start:.3f}–{r.end:.3f}",
                         *(_cell(p[j]) for p in per)])
        tables.append(Table(title, ["segment", "phone", "span (s)",
                                    *(m.model for m in models)], rows, note=note,
                            align=["r", "l", "l", *("r" for _ in models)]))
    return tables


def agreement_table(models: Sequence[ModelMeasures]) -> Table | None:
    """RMSE and correlation with the reference: quantities down, models across."""
    if not any(m.agreement for m in models):
        return None
    quantities: list[tuple[str, str]] = []
    for m in models:
        for a in m.agreement:
            if (a.quantity, a.unit) not in quantities:
                quantities.append((a.quantity, a.unit))
    rows = []
    for q, unit in quantities:
        cells = []
        for m in models:
            a = next((x for x in m.agreement if x.quantity == q), None)
            cells.append(DASH if a is None else f"{fmt(a.rmse, unit)} / {fmt(a.r)}")
        rows.append([q, unit, *cells])
    return Table("Agreement with the reference", ["quantity", "unit", *(m.model for m in models)],
                 rows, note="RMSE / Pearson correlation over the reference's frames within the "
                 "utterance", align=["l", "l", *("r" for _ in models)])


def summary_csv(metrics: Sequence[SummaryMetric], models: Sequence[str]) -> str:
    """The summary as CSV: ``metric, unit, <model>...``, full-precision numbers."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["metric", "unit", *models, "description"])
    for m in metrics:
        w.writerow([m.metric, m.unit, *(num(m.values[n]) for n in models), m.description])
    return buf.getvalue()


#: Columns of events.csv: times in s named ``start``/``end`` as in every festvis table,
#: ``segment`` numbered from 1 (:data:`festvis.segments.FIRST_SEGMENT`).
EVENT_COLUMNS = ("model", "kind", "measure", "segment", "phone", "start", "end", "value",
                 "unit", "reached", "onset_ms", "extremum_ms", "share", "visible")


def events_csv(models: Sequence[ModelMeasures]) -> str:
    """Every event measure of every model as CSV (columns :data:`EVENT_COLUMNS`)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(EVENT_COLUMNS)
    for m in models:
        for r in m.events:
            w.writerow([m.model, r.kind, r.measure, r.index + FIRST_SEGMENT, r.phone,
                        num(r.start), num(r.end),
                        num(r.value), r.unit, num(r.reached), num(r.onset_ms),
                        num(r.extremum_ms), num(r.share),
                        "" if r.visible is None else num(r.visible)])
    return buf.getvalue()


def agreement_csv(models: Sequence[ModelMeasures]) -> str:
    """RMSE and correlation per model and quantity as CSV."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["model", "quantity", "kind", "unit", "rmse", "r", "n"])
    for m in models:
        for a in m.agreement:
            w.writerow([a.model, a.quantity, a.kind, a.unit, num(a.rmse), num(a.r), a.n])
    return buf.getvalue()


def _md_escape(s: str) -> str:
    return s.replace("|", "\\|")


def to_markdown(table: Table) -> str:
    """Render one table as a GitHub-flavoured Markdown section."""
    lines = [f"## {table.title}", ""]
    if table.note:
        lines += [table.note, ""]
    lines.append("| " + " | ".join(_md_escape(h) for h in table.header) + " |")
    align = table.align or ["l"] * len(table.header)
    lines.append("|" + "|".join(" ---: " if a == "r" else " --- " for a in align) + "|")
    for row in table.rows:
        lines.append("| " + " | ".join(_md_escape(c) for c in row) + " |")
    lines.append("")
    return "\n".join(lines)
