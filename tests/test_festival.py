"""``festvis festival``: Festival as a subprocess, its segments and wave, the video."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import require_tool

from festvis.cli import main
from festvis.errors import ToolError, UsageError
from festvis.phonesets import canonical_phones, canonicalize, load_phoneset
from festvis.readers import read
from festvis.segments import Segment, Utterance
from festvis.tts.festival import (
    festival_program,
    festival_text,
    join_utterances,
    run_festival,
    wave_seconds,
)

PROGRAM = (sys.executable, "-m", "festvis")


@pytest.fixture
def festival(tmp_path: Path, monkeypatch) -> str:
    """Real Festival, with HOME pointing at an empty directory (no user .festivalrc)."""
    exe = require_tool("festival")
    home = tmp_path / "home"
    home.mkdir()
    monkeypatch.setenv("HOME", str(home))
    return exe


def festival_phones() -> list[str]:
    """The members of the current voice's phone set, asked from Festival itself."""
    expr = ("(format t \"%l\\n\" (mapcar car (cadr (assoc 'phones "
            "(PhoneSet.description '(phones))))))")
    out = subprocess.run(["festival", "-b", expr], capture_output=True, text=True,
                         check=True, timeout=60).stdout
    return out.strip().strip("()").split()


# ---------------------------------------------------------------- text preparation

def test_text_for_festival_keeps_code_as_text_and_encodes_latin1():
    t = festival_text('Er sagte „nein“ — \\ (zweimal) in Zürich; 你好\n")(system "x")')
    assert t.latin1 == ('Er sagte "nein"  -  \\ (zweimal) in Z\xfcrich;   \n'
                        '")(system "x")').encode("latin-1")
    assert t.ascii == b'Er sagte "nein"  -  \\ (zweimal) in Zurich;   \n")(system "x")'
    assert t.replaced_latin1 == ("你", "好") == t.replaced_ascii


def test_text_control_characters_and_letters_outside_latin1():
    t = festival_text("Stra\u00dfe \u0141\u00f3d\u017a caf\u00e9\x00\x07 \u0153uvre")
    assert t.latin1 == "Stra\xdfe L\xf3dz caf\xe9   oeuvre".encode("latin-1")
    assert t.ascii == b"Strasse Lodz cafe   oeuvre"
    assert t.replaced_latin1 == ()


def test_missing_festival_is_a_clear_tool_error(tmp_path, capsys, monkeypatch):
    missing = tmp_path / "no" / "festival"
    rc = main(["festival", "Hello.", "-o", str(tmp_path / "x.mp4"), "--festival",
               str(missing)])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and "Festival" in err and "not installed" in err
    assert "apt-get install festival" in err
    assert not (tmp_path / "x.mp4").exists()
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(ToolError, match="not found on PATH"):
        festival_program()


def test_text_argument_and_text_file_exclude_each_other(tmp_path, capsys):
    f = tmp_path / "t.txt"
    f.write_text("Hi.")
    assert main(["festival", "Hi.", "--text-file", str(f), "-o", str(tmp_path / "x.mp4")]) == 2
    assert "not both" in capsys.readouterr().err
    assert main(["festival", "-o", str(tmp_path / "x.mp4")]) == 2
    assert "neither" in capsys.readouterr().err


@pytest.mark.parametrize("timeout", ["0", "-1", "nan"])
def test_a_timeout_that_is_not_positive_is_refused_before_festival_runs(tmp_path, capsys,
                                                                        timeout):
    # Regression: --timeout -1 ran Festival and then said it "did not finish within -1 s".
    # The program named does not exist: the refusal comes before Festival is looked for.
    out = tmp_path / "x.mp4"
    assert main(["festival", "Hallo.", "--timeout", timeout, "-o", str(out),
                 "--festival", str(tmp_path / "no-festival")]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "--timeout: Festival's time limit must be" in err
    assert list(tmp_path.iterdir()) == []


def test_join_puts_utterances_end_to_end_on_the_wave_time_axis():
    a = Utterance([Segment("pau", 0.0, 0.2), Segment("b", 0.2, 0.3), Segment("pau", 0.3, 0.5)])
    b = Utterance([Segment("pau", 0.0, 0.1), Segment("m", 0.1, 0.4)])
    joined, slots = join_utterances([(a, 0.55), (b, 0.38)], silences=("pau",))
    assert slots == [0.55, 0.4]  # b's wave is shorter than its segments: padded to 0.4
    got = [(s.label, round(s.start, 6), round(s.end, 6)) for s in joined.segments]
    assert got == [("pau", 0.0, 0.2), ("b", 0.2, 0.3), ("pau", 0.3, 0.55),
                   ("pau", 0.55, 0.65), ("m", 0.65, 0.95)]


# ------------------------------------------------------------------- real Festival

def test_unknown_and_malformed_voice_names(festival, tmp_path):
    with pytest.raises(UsageError, match=r"unknown voice no_such_voice; available: .*kal_diphone"):
        run_festival("Hello.", tmp_path, voice="no_such_voice")
    with pytest.raises(UsageError, match="not a Festival voice name"):
        run_festival("Hello.", tmp_path, voice='kal") (system "true')
    with pytest.raises(UsageError, match="empty"):
        run_festival(" \n ", tmp_path)


TRICKY = 'Bob said "no" (twice),\nthen \\ Zürich\'s map.'


def saved_token_names(utt_file: Path) -> list[str]:
    """The Token items' names in an EST utterance file, read here without festvis's reader.

    Token items are the ones with a ``whitespace`` feature; a quoted value may span lines.
    """
    import re

    text = utt_file.read_text(encoding="latin-1")
    names = []
    value = r'("(?:[^"\\]|\\.)*"|[^"\s]\S*)'
    for m in re.finditer(rf"^\d+ id _\d+ ; name {value} ; (?:punc {value} ; )?whitespace ",
                         text, flags=re.M):
        name = m.group(1)
        if name.startswith('"'):
            name = re.sub(r"\\(.)", r"\1", name[1:-1])
        names.append(name)
    return names


def test_text_with_quotes_backslashes_newlines_reaches_festival_intact(festival, tmp_path):
    work = tmp_path / "work dir"
    work.mkdir()
    result = run_festival(TRICKY, work, voice="kal_diphone")
    tokens = [t for p in result.parts for t in saved_token_names(p.with_suffix(".utt"))]
    assert tokens == ["Bob", "said", "no", "twice", "then", "\\", "Zurich's", "map"]
    assert result.voice == "kal_diphone" and result.phoneset == "radio"
    assert result.text_encoding == "ascii"
    assert any("transliterated" in n for n in result.notes)
    # the Latin-1 version, for non-English voices, keeps the umlaut
    assert "Zürich".encode("latin-1") in (work / "festvis-text.latin1.txt").read_bytes()
    # the segments run to the end of the wave Festival made
    assert result.utterance.end == pytest.approx(wave_seconds(result.wave), abs=1e-6)


def test_words_of_text_with_line_breaks_come_through(festival, tmp_path):
    # Festival saves the whitespace before each token, line breaks included, in the .utt
    result = run_festival(TRICKY, tmp_path)
    words = [w.text.lower() for w in result.utterance.words]
    # (Festival's "'s" has no segments of its own, so it has no time span either)
    assert words == ["bob", "said", "no", "twice", "then", "\\", "zurich", "map"], \
        result.utterance.notes
    assert all(a.end <= b.start + 1e-9 for a, b in zip(result.utterance.words,
                                                        result.utterance.words[1:], strict=False))


@pytest.mark.slow
def test_hostile_long_text_is_synthesized_as_text_and_nothing_runs(festival, tmp_path,
                                                                    monkeypatch):
    # Scheme and shell that would create a file "pwned" in the working directory (the
    # test's and Festival's), if any of it were ever run instead of read as text.
    monkeypatch.chdir(tmp_path)
    unit = ('He said ")(system "touch pwned")" and (quit)\\ "\\" `touch pwned` $(touch pwned) '
            "ok.\n" + " " * 150)
    text = (unit * (10_000 // len(unit) + 1))[:10_000]
    assert len(text) == 10_000
    work = tmp_path / "w"
    work.mkdir()
    result = run_festival(text, work)
    assert not (tmp_path / "pwned").exists() and not (work / "pwned").exists()
    n_units = 10_000 // len(unit)
    tokens = [t for p in result.parts for t in saved_token_names(p.with_suffix(".utt"))]
    assert tokens.count(")(system") == tokens.count("quit)\\") >= n_units
    assert tokens.count("pwned") >= 3 * n_units  # every "touch pwned" was read as words
    assert len(result.parts) >= n_units  # one utterance per sentence, all of them joined
    assert result.utterance.end == pytest.approx(wave_seconds(result.wave), abs=1e-6)


def test_every_radio_phone_maps_to_a_corpus_viseme(festival):
    from festvis.model import load_model
    from festvis.visemes import load_viseme_map, select_targets

    phones = festival_phones()
    assert {"aa", "b", "p", "m", "pau", "zh"} <= set(phones)
    model = load_model()
    vmap = load_viseme_map("default")
    radio = load_phoneset("radio")
    for p in phones:
        # each phone between open vowels, as Festival would say it in a word
        labels = ["pau", "aa", p, "aa", "pau"]
        t = np.cumsum([0.0, 0.1, 0.15, 0.12, 0.15, 0.1])
        utt = Utterance([Segment(lab, float(a), float(b))
                         for lab, a, b in zip(labels, t[:-1], t[1:], strict=True)])
        canon = canonicalize(utt, "radio")
        # the radio set's own mapping, as the first phone of the (possibly split) segment
        assert canon.segments[2].phone == radio.lookup(p)[0], p
        assert canon.segments[2].phone in canonical_phones(), p
        targets = select_targets(canon, vmap, 25.0)
        mine = [tg for tg in targets if tg.segment == 2]
        assert mine or canon.segments[2].is_pause, p
        for tg in mine:
            assert tg.viseme in model.viseme_labels, (p, tg.viseme)
            model.alpha_of(tg.viseme)
    assert radio.name == "radio"
    assert radio.lookup("aa") == ("a:",) and radio.lookup("pau") == ("_",)


def test_bilabials_close_the_lips(festival, tmp_path):
    from festvis.curves import compute_curves
    from festvis.model import load_model
    from festvis.model.measures import measure_alpha

    result = run_festival("Bob may pay me a bomb.", tmp_path)
    utt = canonicalize(result.utterance, "radio")
    model = load_model()
    curves = compute_curves(utt, model, fps=100.0)
    aperture = measure_alpha(model, curves.alpha)["lip_aperture_mm"]
    bilabial = [s for s in utt.segments if s.phone in ("p", "b", "m")]
    assert len(bilabial) >= 7  # b b m p m b m: the b of "bomb" is silent
    vowel_open = []
    for s in utt.segments:
        inside = (curves.times >= s.start) & (curves.times <= s.end)
        if s.phone in ("p", "b", "m"):
            assert aperture[inside].min() < 1.0, (s, aperture[inside].min())
        elif s.phone in ("a:", "E", "aI", "e:", "a"):
            vowel_open.append(aperture[inside].max())
    assert min(vowel_open) > 3.0


def test_festvis_festival_makes_a_video_as_long_as_the_wave(festival, tmp_path):
    from festvis.render.probe import probe

    text = tmp_path / "my text.txt"
    text.write_text("Bob paid. Mama made a map.\n", encoding="utf-8")
    out = tmp_path / "out dir" / "bob and mama.mp4"
    keep = tmp_path / "kept files"
    proc = subprocess.run([*PROGRAM, "festival", "--text-file", str(text), "-o", str(out),
                           "--size", "160x120", "--keep", str(keep)],
                          capture_output=True, text=True, timeout=300, env=dict(os.environ))
    assert proc.returncode == 0, proc.stderr
    wav = keep / "festival.wav"
    seconds = wave_seconds(wav)
    info = probe(out)
    assert info.fps == pytest.approx(25.0)
    assert abs(info.n_frames / info.fps - seconds) <= 1 / info.fps
    assert info.audio_rate is not None
    assert abs(info.audio_samples / info.audio_rate - seconds) <= 1 / info.fps
    joined = read(keep / "festival.segs")
    assert joined.end == pytest.approx(seconds, abs=1e-3)
    assert sorted(p.name for p in keep.glob("utt*.wav")) == ["utt0001.wav", "utt0002.wav"]
