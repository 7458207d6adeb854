"""Readers on small hand-made inputs: every format's variants and every validation error."""

from __future__ import annotations

import io
import sys

import pytest

from festvis.errors import InputError, UsageError
from festvis.readers import FORMATS, read, sniff


def write(tmp_path, name, content, encoding="utf-8"):
    path = tmp_path / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding=encoding)
    return path


def test_formats_listed():
    assert set(FORMATS) == {"festival-segs", "est-utt", "pho", "textgrid", "htk"}


# ---- xlabel / utt.save.segs -------------------------------------------------

SEGS = "#\n0.100 100 _\n0.250 100 h\n0.400 100 a:\n"


def test_festival_segs_end_times(tmp_path):
    utt = read(write(tmp_path, "a.segs", SEGS))
    assert utt.format == "festival-segs"
    assert utt.labels() == ["_", "h", "a:"]
    assert [s.start for s in utt.segments] == pytest.approx([0, 0.1, 0.25])
    assert [s.end for s in utt.segments] == pytest.approx([0.1, 0.25, 0.4])
    assert [s.line for s in utt.segments] == [2, 3, 4]


def test_xlabel_header_separator_nfields(tmp_path):
    text = "signal foo\ntype 0\nseparator ,\nnfields 2\n#\n0.5 121 a, stressed\n1.0 121 b\n"
    utt = read(write(tmp_path, "x.lab", text))
    assert utt.format == "festival-segs"
    assert utt.labels() == ["a", "b"]


def test_xlabel_bad_nfields(tmp_path):
    with pytest.raises(InputError, match="nfields") as info:
        read(write(tmp_path, "x.lab", "nfields two\n#\n0.5 1 a\n"))
    assert info.value.line == 1


def test_xlabel_times_not_increasing(tmp_path):
    with pytest.raises(InputError, match="not increasing") as info:
        read(write(tmp_path, "x.segs", "#\n0.5 1 a\n0.3 1 b\n"))
    assert info.value.line == 3


def test_xlabel_bad_time(tmp_path):
    with pytest.raises(InputError, match="end_time") as info:
        read(write(tmp_path, "x.segs", "#\n0.5 1 a\nzero 1 b\n"))
    assert info.value.line == 3


# ---- MBROLA -----------------------------------------------------------------


def test_pho_commands_comments_flush(tmp_path):
    text = ("; a comment\n;; T=2\n_ 50\n\na 100 0 120 100 110\n#\n;; F=0.5\n"
            "t 20 50 200\n")
    utt = read(write(tmp_path, "x.pho", text))
    assert [s.duration for s in utt.segments] == pytest.approx([0.1, 0.2, 0.04])
    assert utt.segments[1].pitch == ((0.0, 120.0), (100.0, 110.0))
    assert utt.segments[2].pitch == ((50.0, 100.0),)
    assert any("flush" in n for n in utt.notes)


@pytest.mark.parametrize("line, message", [
    ("a", "expected 'phone duration_ms"),
    ("a ten", "duration in ms"),
    ("a -5", "negative duration"),
    ("a 50 10", "pairs"),
    ("a 50 120 100", "between 0 and 100"),
    ("a 50 (10,100", "malformed pitch pair"),
    ("a 50 nan", "pairs"),
    ("a inf", "finite"),
])
def test_pho_errors(tmp_path, line, message):
    with pytest.raises(InputError, match=message) as info:
        read(write(tmp_path, "x.pho", "_ 50\n" + line + "\n"), "pho")
    assert info.value.line == 2


# ---- HTK --------------------------------------------------------------------


def test_htk_100ns_units(tmp_path):
    utt = read(write(tmp_path, "x.lab", "0 1000000 sil\n1000000 2500000 a\n"))
    assert utt.format == "htk"
    assert utt.segments[1].start == pytest.approx(0.1)
    assert utt.segments[1].end == pytest.approx(0.25)


def test_htk_seconds_when_decimal(tmp_path):
    utt = read(write(tmp_path, "x.txt", "0.0\t0.5\ta\n0.5\t0.75\tb\n"))
    assert utt.format == "htk" and utt.end == pytest.approx(0.75)
    assert any("seconds" in n for n in utt.notes)


def test_htk_state_level_full_context_merged(tmp_path):
    lab = "".join(f"{i * 100} {(i + 1) * 100} x^x-pau+a=b@x_x/A:0[{i + 2}]\n" for i in range(5))
    lab += "500 900 x^pau-a+b=x@1_1/A:0[2]\n"
    utt = read(write(tmp_path, "s.lab", lab))
    assert utt.labels() == ["pau", "a"]
    assert utt.segments[0].end == pytest.approx(500e-7)


def test_htk_overlap(tmp_path):
    with pytest.raises(InputError, match="overlap") as info:
        read(write(tmp_path, "x.lab", "0 100 a\n50 200 b\n"))
    assert info.value.line == 2


def test_htk_negative_duration(tmp_path):
    with pytest.raises(InputError, match="negative duration") as info:
        read(write(tmp_path, "x.lab", "0 100 a\n300 200 b\n"))
    assert info.value.line == 2


def test_htk_absurd_duration(tmp_path):
    with pytest.raises(InputError, match="more than"):
        read(write(tmp_path, "x.lab", "0 100000000000000 a\n"))


def test_htk_mlf_refused(tmp_path):
    with pytest.raises(InputError, match="master label file"):
        read(write(tmp_path, "x.mlf", "#!MLF!#\n\"*/a.lab\"\n0 100 a\n.\n"), "htk")


def test_gap_becomes_pause(tmp_path):
    utt = read(write(tmp_path, "x.lab", "1000000 2000000 a\n3000000 4000000 b\n"))
    assert utt.labels() == ["", "a", "", "b"]
    assert utt.phones() == ["_", None, "_", None]
    assert utt.segments[2].start == pytest.approx(0.2) and utt.segments[2].end == \
        pytest.approx(0.3)
    assert any("2 gap(s)" in n for n in utt.notes)


def test_zero_length_kept_and_noted(tmp_path):
    utt = read(write(tmp_path, "x.lab", "0 100 a\n100 100 b\n100 300 c\n"))
    assert utt.labels() == ["a", "b", "c"]
    assert utt.segments[1].duration == 0
    assert any("zero-length" in n and "'b' at line 2" in n for n in utt.notes)


# ---- EST utterance -----------------------------------------------------------

EST = """EST_File utterance
DataType ascii
version 2
EST_Header_End
Features max_id 3 ; type Text ;
Stream_Items
1 id _1 ; name pau ; end 0.1 ;
2 id _2 ; name "a b" ; end 0.3 ;
3 id _3 ; name t ; end 0.35 ;
End_of_Stream_Items
Relations
Relation Segment ; ()
2 2 0 0 3 1
1 1 0 0 2 0
3 3 0 0 0 2
End_of_Relation
End_of_Relations
End_of_Utterance
"""


def test_est_follows_next_links_and_quotes(tmp_path):
    utt = read(write(tmp_path, "x.utt", EST))
    assert utt.labels() == ["pau", "a b", "t"]
    assert utt.segments[2].start == pytest.approx(0.3)
    assert utt.segments[1].line == 8


def test_est_without_segment_relation(tmp_path):
    text = EST.split("Relation Segment")[0] + "End_of_Relations\n"
    with pytest.raises(InputError, match="no Segment relation"):
        read(write(tmp_path, "x.utt", text))


def test_est_missing_end(tmp_path):
    with pytest.raises(InputError, match="no end time") as info:
        read(write(tmp_path, "x.utt", EST.replace("name t ; end 0.35 ;", "name t ;")))
    assert info.value.line == 9


# ---- TextGrid ----------------------------------------------------------------

LONG = '''File type = "ooTextFile"
Object class = "TextGrid"

xmin = 0
xmax = 0.5
tiers? <exists>
size = 2
item []:
    item [1]:
        class = "IntervalTier"
        name = "words"
        xmin = 0
        xmax = 0.5
        intervals: size = 1
        intervals [1]:
            xmin = 0
            xmax = 0.5
            text = "ja"
    item [2]:
        class = "IntervalTier"
        name = "phones"
        xmin = 0
        xmax = 0.5
        intervals: size = 3
        intervals [1]:
            xmin = 0
            xmax = 0.1
            text = ""
        intervals [2]:
            xmin = 0.1
            xmax = 0.2
            text = "j"
        intervals [3]:
            xmin = 0.2
            xmax = 0.5
            text = "a:"
'''

SHORT = '''File type = "ooTextFile"
Object class = "TextGrid"

0
0.5
<exists>
1
"IntervalTier"
"MAU"
0
0.5
2
0
0.2
"<p:>"
0.2
0.5
"a:"
'''


@pytest.mark.parametrize("encoding, bom", [("utf-8", b""), ("utf-8", b"\xef\xbb\xbf"),
                                           ("utf-16-be", b"\xfe\xff"),
                                           ("utf-16-le", b"\xff\xfe")])
def test_textgrid_long_encodings(tmp_path, encoding, bom):
    path = write(tmp_path, "x.TextGrid", bom + LONG.encode(encoding))
    utt = read(path)
    assert utt.labels() == ["", "j", "a:"]
    assert [s.line for s in utt.segments] == [26, 30, 34]
    assert [w.text for w in utt.words] == ["ja"]


def test_textgrid_short_format(tmp_path):
    utt = read(write(tmp_path, "x.TextGrid", SHORT))
    assert utt.labels() == ["<p:>", "a:"]
    assert utt.segments[1].line == 16


def test_textgrid_extension_is_only_a_hint(tmp_path):
    utt = read(write(tmp_path, "x.pho", SHORT))
    assert utt.format == "textgrid"


def test_textgrid_negative_time(tmp_path):
    text = LONG.replace("            xmin = 0.1\n", "            xmin = -0.1\n", 1)
    with pytest.raises(InputError, match="negative") as info:
        read(write(tmp_path, "x.TextGrid", text))
    assert info.value.line == 30


def test_textgrid_overlap(tmp_path):
    text = LONG.replace("            xmin = 0.2\n", "            xmin = 0.15\n", 1)
    with pytest.raises(InputError, match="overlap") as info:
        read(write(tmp_path, "x.TextGrid", text))
    assert info.value.line == 34


def test_textgrid_where_praatio_and_praat_disagree_is_read_as_praat_does(tmp_path):
    # "intervals: size = 2" above three intervals: Praat reads the two it was told of and
    # stops; praatio reads all three. festvis follows Praat and says so.
    text = LONG.replace("intervals: size = 3", "intervals: size = 2")
    utt = read(write(tmp_path, "x.TextGrid", text))
    assert [(s.label, s.start, s.end) for s in utt.segments] == [("", 0.0, 0.1),
                                                                  ("j", 0.1, 0.2)]
    assert any("praatio and festvis's Praat reader disagree" in n for n in utt.notes)
    assert [s.line for s in utt.segments] == [26, 30]  # the xmin line of each interval


def test_textgrid_truncated(tmp_path):
    with pytest.raises(InputError, match="TextGrid") as info:
        read(write(tmp_path, "x.TextGrid", LONG[: LONG.index("intervals [3]")]))
    assert info.value.file.endswith("x.TextGrid")


def test_textgrid_point_tier_refused(tmp_path):
    text = SHORT.replace('"IntervalTier"\n"MAU"\n0\n0.5\n2\n0\n0.2\n"<p:>"\n0.2\n0.5\n"a:"\n',
                         '"TextTier"\n"MAU"\n0\n0.5\n1\n0.2\n"x"\n')
    with pytest.raises(InputError, match="point tier"):
        read(write(tmp_path, "x.TextGrid", text), tier="MAU")


def test_praat_binary_textgrid(tmp_path):
    data = b"ooBinaryFile\x08TextGrid" + bytes(range(40))
    with pytest.raises(InputError, match="save it as a text file"):
        read(write(tmp_path, "x.TextGrid", data))


def test_tier_only_for_textgrids(tmp_path):
    with pytest.raises(UsageError, match="TextGrids only"):
        read(write(tmp_path, "x.segs", SEGS), tier="phones")


# ---- decoding, sniffing, stdin ---------------------------------------------------


def test_empty_file(tmp_path):
    with pytest.raises(InputError, match="empty"):
        read(write(tmp_path, "x.lab", "  \n\n"))


def test_binary_file(tmp_path):
    with pytest.raises(InputError, match="not a text file"):
        read(write(tmp_path, "x.lab", bytes(range(256)) * 4))


def test_missing_file(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        read(tmp_path / "nope.pho")


def test_unknown_format_name(tmp_path):
    with pytest.raises(UsageError, match="unknown format"):
        read(write(tmp_path, "x.segs", SEGS), "wav")


def test_unrecognised_content(tmp_path):
    with pytest.raises(InputError, match="cannot tell the format"):
        read(write(tmp_path, "x.txt", "hello world this is prose\n"))


def test_latin1_pho(tmp_path):
    path = write(tmp_path, "x.pho", "; Grüße\n_ 50\na 60\n".encode("latin-1"))
    utt = read(path)
    assert utt.labels() == ["_", "a"]
    assert "decoded as iso-8859-1" in utt.notes


def test_crlf_line_ends(tmp_path):
    utt = read(write(tmp_path, "x.pho", b"_ 50\r\na 60\r\n"))
    assert utt.labels() == ["_", "a"]


@pytest.mark.parametrize("content, fmt", [(SEGS, "festival-segs"), (EST, "est-utt"),
                                          ("_ 50\na 60\n", "pho"), (LONG, "textgrid"),
                                          ("0 100 a\n", "htk")])
def test_sniff(content, fmt):
    assert sniff(content) == fmt


def test_stdin(monkeypatch):
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(SHORT.encode("utf-16"))))
    utt = read("-")
    assert utt.source == "-" and utt.format == "textgrid" and utt.labels() == ["<p:>", "a:"]


def test_stdin_error_names_stdin(monkeypatch):
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(b"#\n0.5 1 a\n0.2 1 b\n")))
    with pytest.raises(InputError) as info:
        read("-")
    assert str(info.value).startswith("<stdin>:3: ")


def test_audio_found_beside_input(tmp_path):
    lab = write(tmp_path, "utt1.lab", "0 1000000 a\n")
    assert read(lab).audio is None
    (tmp_path / "utt1.wav").write_bytes(b"RIFF")
    utt = read(lab)
    assert utt.audio == tmp_path / "utt1.wav"
    assert not any("audio" in n for n in utt.notes)  # reading uses none; commands say


def test_textgrid_old_short_header(tmp_path):
    old = SHORT.replace('File type = "ooTextFile"', 'File type = "ooTextFile short"')
    utt = read(write(tmp_path, "x.txt", old))
    assert utt.format == "textgrid" and utt.labels() == ["<p:>", "a:"]


# ---- edges the mutation run found untested ------------------------------------


def test_xlabel_nfields_must_be_at_least_one(tmp_path):
    path = write(tmp_path, "x.lab", "separator ;\nnfields 0\n#\n0.1 125 a\n0.2 125 b\n")
    with pytest.raises(InputError, match="nfields must be at least 1") as info:
        read(path)
    assert info.value.line == 2


def test_htk_times_must_be_finite(tmp_path):
    path = write(tmp_path, "x.lab", "0 1000000 a\n1000000 nan b\n")
    with pytest.raises(InputError, match="times must be finite") as info:
        read(path, "htk")
    assert info.value.line == 2


def test_htk_state_labels_merge_into_their_phone(tmp_path):
    # HVite state-level output: a[2] a[3] are one /a/, b[2] b[3] one /b/
    path = write(tmp_path, "x.lab", "0 1000000 a[2]\n1000000 2000000 a[3]\n"
                 "2000000 3000000 b[2]\n3000000 4000000 b[3]\n")
    got = [(s.label, round(s.start, 6), round(s.end, 6)) for s in read(path, "htk").segments]
    assert got == [("a", 0.0, 0.2), ("b", 0.2, 0.4)]


def test_textgrid_with_one_unnamed_tier_of_phones_is_read(tmp_path):
    words_tier = LONG[LONG.index("    item [1]:"):LONG.index("    item [2]:")]
    text = (LONG.replace(words_tier, "").replace("size = 2\nitem []:", "size = 1\nitem []:")
            .replace("item [2]:", "item [1]:").replace('name = "phones"', 'name = "xyz"'))
    utt = read(write(tmp_path, "x.TextGrid", text))
    assert utt.labels() == ["", "j", "a:"]
    assert "phone tier: 'xyz'" in utt.notes


def test_textgrid_in_utf16_without_bom(tmp_path):
    utt = read(write(tmp_path, "x.TextGrid", LONG.encode("utf-16-le")))
    assert utt.labels() == ["", "j", "a:"]
    assert utt.notes[0] == "decoded as utf-16-le"


def test_a_damaged_byte_in_a_utf8_file_is_reported_where_it_is(tmp_path):
    # UTF-8 elsewhere (the umlaut), one stray Latin-1 byte on line 3, column 3
    data = "_ 0.1\nmü 0.2\n".encode() + b"a \xe4 0.3\n"  # 6 + 8 + 2 bytes before it
    path = write(tmp_path, "x.pho", data)
    with pytest.raises(InputError, match=r"not valid UTF-8: byte 0xe4 at column 3 \(byte 16 "
                       r"of the file\)") as info:
        read(path)
    assert info.value.line == 3
