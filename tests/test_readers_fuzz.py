"""Property tests: random and mutated inputs never make a reader crash or hang.

Whatever the bytes, reading (and canonicalizing) either succeeds or raises a
FestvisError; any other exception is a bug. Each call runs under an alarm so a
reader that loops forever fails the test instead of hanging the suite.
"""

from __future__ import annotations

import contextlib

import pytest
from fuzz_harness import time_limit
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from festvis.errors import FestvisError
from festvis.phonesets import canonicalize
from festvis.readers import FORMATS, parse_text
from festvis.readers._text import decode
from tests.conftest import REALDATA

SETTINGS = settings(max_examples=150, deadline=2000, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow])
CALL_LIMIT_S = 10


def attempt(data: bytes, fmt: str | None, *, tier: str | None = None) -> None:
    """Read ``data`` as ``fmt``; only FestvisError may escape."""
    with time_limit(CALL_LIMIT_S):
        try:
            utt = parse_text(decode(data, "fuzz"), fmt, tier=tier)
            for mode in ("error", "warn"):
                with contextlib.suppress(FestvisError):
                    canonicalize(utt, unknown=mode)
        except FestvisError as exc:
            assert "\n" not in str(exc)


def real_samples() -> list[bytes]:
    paths = [p for p in sorted(REALDATA.glob("*/*")) if p.is_file()
             and p.parent.name != "phonesets" and not p.name.endswith((".txt", ".md"))]
    # keep the examples small: the first 3 kB of each file
    return [p.read_bytes()[:3000] for p in paths]


SAMPLES = real_samples()
FMTS = st.sampled_from((None, *FORMATS))


@st.composite
def mutated(draw) -> bytes:
    data = bytearray(draw(st.sampled_from(SAMPLES)))
    for _ in range(draw(st.integers(1, 4))):
        op = draw(st.sampled_from(("delete", "insert", "replace", "truncate", "dupline",
                                   "digit")))
        if not data:
            break
        i = draw(st.integers(0, len(data) - 1))
        if op == "delete":
            del data[i:i + draw(st.integers(1, 50))]
        elif op == "insert":
            data[i:i] = draw(st.binary(min_size=1, max_size=20))
        elif op == "replace":
            data[i] = draw(st.integers(0, 255))
        elif op == "truncate":
            del data[i:]
        elif op == "dupline":
            j = data.find(b"\n", i)
            k = data.rfind(b"\n", 0, i)
            if j > k >= 0:
                data[j:j] = data[k:j]
        else:
            data[i:i] = draw(st.sampled_from((b"-", b"-1e309", b"nan", b"1e400", b"99999999",
                                              b"\"", b"!", b"<exists>", b"\x00", b";;T=0")))
    return bytes(data)


LINE_TOKENS = st.sampled_from(("0", "1", "-1", "0.5", "1e9", "100", "nan", "a", "a:", "_",
                               "<p:>", "(10,100)", "#", ";", ";;", "\"", "\"\"", "x^a-b+c",
                               "[2]", "item", "=", "EST_File", "utterance", "size", "\t"))


@st.composite
def token_text(draw) -> bytes:
    head = draw(st.sampled_from(("", "#\n", "EST_File utterance\nStream_Items\n",
                                 'File type = "ooTextFile"\nObject class = "TextGrid"\n',
                                 "separator ;\nnfields 1\n#\n")))
    lines = draw(st.lists(st.lists(LINE_TOKENS, min_size=0, max_size=6).map(" ".join),
                          min_size=0, max_size=30))
    return (head + "\n".join(lines)).encode(draw(st.sampled_from(("utf-8", "utf-16"))))


@SETTINGS
@given(data=st.binary(max_size=400), fmt=FMTS)
def test_random_bytes(data, fmt):
    attempt(data, fmt)


@SETTINGS
@given(data=mutated(), fmt=FMTS)
def test_mutated_real_files(data, fmt):
    attempt(data, fmt)


@SETTINGS
@given(data=token_text(), fmt=FMTS)
def test_token_soup(data, fmt):
    attempt(data, fmt)


@SETTINGS
@given(data=mutated(), tier=st.sampled_from(("MAU", "phones", "words", "ORT", "x")))
def test_mutated_with_tier(data, tier):
    with contextlib.suppress(FestvisError):
        attempt(data, "textgrid", tier=tier)


@pytest.mark.parametrize("sample", range(len(SAMPLES)))
def test_every_truncation_point_sampled(sample):
    data = SAMPLES[sample]
    for cut in range(0, len(data), max(1, len(data) // 25)):
        attempt(data[:cut], None)
