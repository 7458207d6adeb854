"""Festival EST utterance files (``EST_File utterance``, written by ``utt.save``).

The file lists every item once (``Stream_Items``: ``n id _k ; name x ; end t ;``)
and then the relations as node tables (``node item up down next prev``). The
segmentation is the ``Segment`` relation in ``next`` order with the items' ``end``
times; each segment starts where the previous ended. Words come from the ``Word``
relation, timed by the segments below them in ``SylStructure``.
"""

from __future__ import annotations

from ..errors import InputError
from ..fields import parse_number
from ..segments import Utterance, Word
from ._text import Text
from .validate import RawSegment, build_utterance

NAME = "est-utt"


def _features(body: str, src: str, lineno: int) -> dict[str, str]:
    """Parse ``key value ; key value ;`` with double-quoted values (backslash escapes)."""
    feats: dict[str, str] = {}
    i, n = 0, len(body)
    while i < n:
        while i < n and body[i] in " \t;":
            i += 1
        if i >= n:
            break
        j = i
        while j < n and body[j] not in " \t":
            j += 1
        key = body[i:j]
        i = j
        while i < n and body[i] in " \t":
            i += 1
        if i < n and body[i] == '"':
            i += 1
            value = []
            while i < n and body[i] != '"':
                if body[i] == "\\" and i + 1 < n:
                    i += 1
                value.append(body[i])
                i += 1
            if i >= n:
                raise InputError("unterminated quoted feature value", file=src, line=lineno)
            i += 1
            feats[key] = "".join(value)
        else:
            j = i
            while j < n and body[j] != ";":
                j += 1
            feats[key] = body[i:j].strip()
            i = j
    return feats


def _open_quote(line: str) -> bool:
    """True when ``line`` ends inside a double-quoted value (backslash escapes)."""
    inside, escaped = False, False
    for ch in line:
        if escaped:
            escaped = False
        elif ch == "\\" and inside:
            escaped = True
        elif ch == '"':
            inside = not inside
    return inside


def _logical_lines(lines: list[str]) -> list[tuple[int, str]]:
    """``(first line number, line)``, physical lines joined where a quoted value runs on.

    Festival writes feature values as they are: the whitespace before a token (and the
    ``iform`` text) keeps the text's line breaks inside the quotes.
    """
    out: list[tuple[int, str]] = []
    i = 0
    while i < len(lines):
        start, line = i + 1, lines[i]
        while _open_quote(line) and i + 1 < len(lines):
            i += 1
            line += "\n" + lines[i]
        out.append((start, line))
        i += 1
    return out


_Node = tuple[int, int, int, int, int, int]  # node item up down next prev


def _relation_node(s: str, src: str, lineno: int) -> _Node:
    fields = s.split()
    try:
        node, item, up, down, nxt, prev = (int(f) for f in fields[:6])
        if len(fields) != 6:
            raise ValueError
    except ValueError:
        raise InputError(f"expected relation node 'node item up down next prev', found "
                         f"{s[:40]!r}", file=src, line=lineno) from None
    return node, item, up, down, nxt, prev


def _sections(lines: list[str], src: str
              ) -> tuple[dict[int, tuple[dict[str, str], int]], dict[str, dict[int, _Node]]]:
    """The items (features and line, by number) and the relations (nodes, by name)."""
    items: dict[int, tuple[dict[str, str], int]] = {}
    relations: dict[str, dict[int, _Node]] = {}
    section = "header"
    current: dict[int, _Node] | None = None
    for lineno, line in _logical_lines(lines):
        s = line.strip()
        if not s or (section == "header" and s != "Stream_Items"):
            continue
        if section == "header":
            section = "items"
        elif section == "items" and s == "End_of_Stream_Items":
            section = "relations"
        elif section == "items":
            num, _, body = s.partition(" ")
            try:
                items[int(num)] = (_features(body, src, lineno), lineno)
            except ValueError:
                raise InputError(f"expected 'number id ... ;' item line, found {s[:40]!r}",
                                 file=src, line=lineno) from None
        elif s.startswith("Relation "):
            current = relations.setdefault(s.split()[1], {})
        elif s == "End_of_Relation":
            current = None
        elif s not in ("Relations", "End_of_Relations", "End_of_Utterance") and current is not None:
            node = _relation_node(s, src, lineno)
            current[node[0]] = node
    if section == "header":
        raise InputError("no Stream_Items section", file=src)
    return items, relations


def _segments(seg_rel: dict[int, _Node], items: dict[int, tuple[dict[str, str], int]],
              src: str) -> tuple[list[RawSegment], dict[int, tuple[float, float]]]:
    """The segments in ``Segment`` relation order (start = previous end), and each item's
    times."""
    raw: list[RawSegment] = []
    prev_end = 0.0
    seg_times: dict[int, tuple[float, float]] = {}
    for node in _chain(seg_rel, src):
        item = seg_rel[node][1]
        if item not in items:
            raise InputError(f"Segment relation names item {item}, which is not listed",
                             file=src)
        feats, lineno = items[item]
        if "end" not in feats:
            raise InputError(f"segment {feats.get('name', '?')!r} has no end time", file=src,
                             line=lineno)
        end = parse_number(feats["end"], "end time", file=src, line=lineno)
        if end < prev_end - 1e-6:
            raise InputError(f"time not increasing: {end:g} s after {prev_end:g} s", file=src,
                             line=lineno)
        raw.append(RawSegment(feats.get("name", ""), prev_end, end, lineno))
        seg_times[item] = (prev_end, end)
        prev_end = max(prev_end, end)
    return raw, seg_times


def parse(text: Text, *, tier: str | None = None) -> Utterance:
    """Read a Festival EST utterance file.

    Raises
    ------
    InputError
        Without a ``Segment`` relation, or for malformed item or relation lines.
    """
    src = text.source
    lines = text.lines()
    if not lines or not lines[0].strip().startswith("EST_File utterance"):
        raise InputError("not a Festival EST utterance file: expected 'EST_File utterance' "
                         "on the first line", file=src, line=1)
    items, relations = _sections(lines, src)
    seg_rel = relations.get("Segment")
    if not seg_rel:
        raise InputError("no Segment relation (the utterance has no timed segments; "
                         "synthesize it before saving)", file=src)
    raw, seg_times = _segments(seg_rel, items, src)
    words = _words(relations, items, seg_times, src)
    return build_utterance(raw, source=src, fmt=NAME, words=words)


def _chain(rel: dict[int, tuple[int, int, int, int, int, int]], src: str) -> list[int]:
    """Nodes of a list relation in ``next`` order."""
    heads = [n for n, v in rel.items() if v[5] == 0 and v[2] == 0]
    if not heads:
        raise InputError("the Segment relation has no first node", file=src)
    order, seen = [], set()
    node = min(heads)
    while node and node not in seen:
        if node not in rel:
            raise InputError(f"the Segment relation links to missing node {node}", file=src)
        seen.add(node)
        order.append(node)
        node = rel[node][4]
    return order


def _words(relations, items, seg_times, src) -> list[Word]:
    word_rel = relations.get("Word")
    tree = relations.get("SylStructure")
    if not word_rel or not tree:
        return []
    by_item = {v[1]: v for v in tree.values()}
    words = []
    try:
        order = _chain(word_rel, src)
    except InputError:
        return []
    for node in order:
        item = word_rel[node][1]
        top = by_item.get(item)
        if top is None:
            continue
        times = []
        stack, seen = [top[3]], set()
        while stack:
            n = stack.pop()
            if not n or n in seen or n not in tree:
                continue
            seen.add(n)
            _, it, _, down, nxt, _ = tree[n]
            if it in seg_times:
                times.append(seg_times[it])
            stack.extend([down, nxt])
        if times and item in items:
            words.append(Word(items[item][0].get("name", ""), min(t[0] for t in times),
                              max(t[1] for t in times)))
    return words
