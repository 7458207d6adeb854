"""The comparison report as one HTML page that works offline.

Everything the page shows is inline (the style sheet, the tables) or a file in
the report directory named by a relative path (plots, video, CSV files): it
loads no script, font or image from the network, so it can be opened from a
disk, a USB stick or an e-mail attachment unpacked anywhere.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from html import escape

from .table import Table

_STYLE = """
body { font: 15px/1.45 system-ui, -apple-system, "Segoe UI", Roboto, sans-serif;
       margin: 2em auto; max-width: 1200px; padding: 0 1em; color: #1a1a1a; }
h1 { font-size: 1.5em; margin-bottom: .2em; }
h2 { font-size: 1.2em; margin-top: 2em; border-bottom: 1px solid #ddd; }
.meta { color: #555; }
.meta td { padding: 0 1em 0 0; vertical-align: top; }
.meta td:first-child { white-space: nowrap; }
table.data { border-collapse: collapse; margin: .5em 0 1em; font-size: 13px; }
table.data th, table.data td { border: 1px solid #ddd; padding: 3px 8px; }
table.data th { background: #f3f3f3; }
table.data td.r { text-align: right; font-variant-numeric: tabular-nums; }
figure { margin: 1em 0; }
figure img { max-width: 100%; border: 1px solid #eee; }
figcaption { color: #555; font-size: 13px; }
video { max-width: 100%; background: #000; }
.note { color: #555; font-size: 13px; }
.warn { color: #8a4b00; }
"""


@dataclass(frozen=True)
class Figure:
    """A plot in the report: the image to show and the other files of the same plot."""

    src: str
    caption: str
    alternatives: Sequence[tuple[str, str]] = ()  # (label, relative path)


@dataclass(frozen=True)
class Page:
    """What the report page shows.

    Attributes
    ----------
    title
        Page title.
    meta
        (key, value) pairs shown under the title (input, models, frame rate ...).
    figures
        The plots, relative paths.
    tables
        The measure tables, in order.
    video
        Relative path of the side-by-side video, or None.
    video_note
        A line shown with the video (or in its place, why there is none).
    downloads
        (label, relative path) of the report's data files.
    notes
        Things the reader should know (notes from reading the input, warnings).
    """

    title: str
    meta: Sequence[tuple[str, str]] = ()
    figures: Sequence[Figure] = ()
    tables: Sequence[Table] = ()
    video: str | None = None
    video_note: str = ""
    downloads: Sequence[tuple[str, str]] = ()
    notes: Sequence[str] = field(default_factory=list)


def table_html(table: Table) -> str:
    """Render one :class:`~festvis.compare.table.Table` as an HTML section."""
    align = table.align or ["l"] * len(table.header)
    out = [f"<h2>{escape(table.title)}</h2>"]
    if table.note:
        out.append(f'<p class="note">{escape(table.note)}</p>')
    out.append('<table class="data">')
    out.append("<thead><tr>" + "".join(f"<th>{escape(h)}</th>" for h in table.header)
               + "</tr></thead>")
    out.append("<tbody>")
    for row in table.rows:
        cells = "".join(
            f'<td class="{"r" if a == "r" else "l"}">{escape(c)}</td>'
            for c, a in zip(row, align, strict=False))
        out.append(f"<tr>{cells}</tr>")
    out.append("</tbody></table>")
    return "\n".join(out)


def render_page(page: Page) -> str:
    """Return the complete HTML document of the report."""
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en">',
        "<head>",
        '<meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{escape(page.title)}</title>",
        f"<style>{_STYLE}</style>",
        "</head>",
        "<body>",
        f"<h1>{escape(page.title)}</h1>",
    ]
    if page.meta:
        parts.append('<table class="meta">')
        for k, v in page.meta:
            parts.append(f"<tr><td>{escape(k)}</td><td>{escape(v)}</td></tr>")
        parts.append("</table>")
    for n in page.notes:
        parts.append(f'<p class="note warn">{escape(n)}</p>')
    if page.video is not None or page.video_note:
        parts.append("<h2>Side-by-side video</h2>")
        if page.video is not None:
            src = escape(page.video, quote=True)
            parts.append(f'<video controls preload="metadata" src="{src}">'
                         f'<a href="{src}">{escape(page.video)}</a></video>')
        if page.video_note:
            parts.append(f'<p class="note">{escape(page.video_note)}</p>')
    for fig in page.figures:
        src = escape(fig.src, quote=True)
        alts = " ".join(f'<a href="{escape(p, quote=True)}">{escape(label)}</a>'
                        for label, p in fig.alternatives)
        parts.append("<figure>")
        parts.append(f'<img src="{src}" alt="{escape(fig.caption, quote=True)}">')
        parts.append(f"<figcaption>{escape(fig.caption)} {alts}</figcaption>")
        parts.append("</figure>")
    for t in page.tables:
        parts.append(table_html(t))
    if page.downloads:
        parts.append("<h2>Data</h2><ul>")
        for label, p in page.downloads:
            parts.append(f'<li><a href="{escape(p, quote=True)}">{escape(label)}</a></li>')
        parts.append("</ul>")
    parts += ['<p class="note">Written by festvis compare.</p>', "</body>", "</html>", ""]
    return "\n".join(parts)
