"""IMS German Festival: its phone set (lexicon/ims_german.toml) on segment files in it.

IMS German Festival cannot be installed where festvis is built, so these tests use
segment files in its phone set, written the way Festival writes them: utt.save.segs
(xlabel) and the .pho that MBROLA_Synth hands to MBROLA (save_segments_mbrola: one
entry per line followed by an empty line, F0 targets in percent of the segment).
That .pho is spoken by the real MBROLA (Debian's de2), as IMS German does.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from festvis.phonesets import canonical_phones, canonicalize, detect_phoneset, load_phoneset
from festvis.readers import read

# "Guten Tag, wie geht es Ihnen?" as IMS German gives it to MBROLA de2 (German SAMPA):
# label, duration in ms, F0 targets (position %, Hz)
GUTEN_TAG = [
    ("_", 100, []), ("g", 55, [(0, 118)]), ("u:", 95, [(50, 124)]), ("t", 70, []),
    ("@", 40, []), ("n", 60, [(100, 112)]), ("t", 80, []), ("a:", 160, [(20, 135), (80, 120)]),
    ("k", 95, []), ("_", 180, []), ("v", 60, [(0, 115)]), ("i:", 80, []),
    ("g", 55, []), ("e:", 110, [(50, 128)]), ("t", 60, []), ("?", 30, []), ("E", 70, []),
    ("s", 85, []), ("?", 30, []), ("i:", 90, [(50, 140)]), ("n", 55, []), ("@", 45, []),
    ("n", 90, [(100, 105)]), ("_", 200, []),
]
CANONICAL = [lab for lab, _, _ in GUTEN_TAG]


def write_segs(path: Path, entries) -> Path:
    # As utt.save.segs writes: "#", then "end 100 name" with end times in seconds.
    t, lines = 0.0, ["#"]
    for label, ms, _ in entries:
        t += ms / 1000
        lines.append(f"{t:.4f} 100 {label}")
    path.write_text("\n".join(lines) + "\n", encoding="latin-1")
    return path


def write_festival_pho(path: Path, entries) -> Path:
    # As Festival's save_segments_mbrola writes: "name dur [pos f0]* " and an empty line.
    out = []
    for label, ms, targets in entries:
        out.append(f"{label} {ms} " + "".join(f"{p} {f} " for p, f in targets))
        out.append("")
    path.write_text("\n".join(out) + "\n", encoding="latin-1")
    return path


def mbrola_readme_phones(path: Path) -> list[str]:
    """The phone symbols listed in an MBROLA German voice readme (de1.txt)."""
    phones, inside = [], False
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.startswith("SAMPA\t"):
            inside = True
            continue
        if inside and line.startswith("Please note"):
            break
        if inside and line.strip() and not line.startswith(("Only", "---")):
            phones.append(line.split()[0])
    return phones


def test_ims_german_covers_every_phone_of_the_mbrola_german_voices(realdata, tmp_path):
    ps = load_phoneset("ims_german")
    assert ps.name == "ims_german" and ps.language == "de"
    listed = mbrola_readme_phones(realdata / "phonesets" / "mbrolav_de1_de1.txt")
    assert {"_", "p", "pf", "tS", "aI", "OY", "2:", "9", "6", "E^", "o~", "at"} <= set(listed)
    labels = [p for p in listed if p != "at"]  # breath noise: a non-speech label
    path = write_segs(tmp_path / "all.segs", [(lab, 80, []) for lab in labels])
    utt = canonicalize(read(path), "ims_german")
    assert len(utt.segments) == len(labels)
    assert set(utt.phones()) <= set(canonical_phones())
    assert utt.phones() == [ps.lookup(lab)[0] for lab in labels]  # no label left unmapped
    # German SAMPA maps onto itself
    same = [seg.phone for seg, lab in zip(utt.segments, labels, strict=True)
            if lab in ("_", "p", "b", "m", "f", "v", "a:", "i:", "u:", "aI", "pf", "ts", "tS")]
    assert same == [lab for lab in labels
                    if lab in ("_", "p", "b", "m", "f", "v", "a:", "i:", "u:", "aI", "pf",
                               "ts", "tS")]


def test_ims_german_segs_file_reads_and_maps(tmp_path):
    path = write_segs(tmp_path / "utt0001.segs", GUTEN_TAG)
    utt = read(path)
    assert utt.format == "festival-segs"
    assert utt.labels() == CANONICAL
    assert detect_phoneset(utt.labels()) in ("sampa_de", "mbrola_de", "ims_german")
    mapped = canonicalize(utt, "ims_german")
    assert mapped.phones() == CANONICAL
    assert mapped.end == pytest.approx(sum(ms for _, ms, _ in GUTEN_TAG) / 1000, abs=1e-4)


def test_the_pho_festival_hands_to_mbrola_reads_with_durations_and_pitch(tmp_path):
    path = write_festival_pho(tmp_path / "utt0001.pho", GUTEN_TAG)
    utt = canonicalize(read(path), "ims_german")
    assert utt.format == "pho"
    assert utt.phones() == CANONICAL
    ends = [s.end for s in utt.segments]
    t, expected = 0.0, []
    for _, ms, _ in GUTEN_TAG:
        t += ms / 1000
        expected.append(t)
    assert ends == pytest.approx(expected, abs=1e-9)
    a = utt.segments[7]  # a: with two targets
    assert a.pitch == ((20.0, 135.0), (80.0, 120.0))


def test_ims_and_lexicon_spellings_map_to_the_same_phones(tmp_path):
    # syllabic consonants and "Q" (German SAMPA lexicons), MBROLA de4 "?" onsets,
    # de6 _loud suffixes, short closed vowels: all read in the ims_german set
    entries = [("_", 100, []), ("h", 60, []), ("a:", 120, []), ("b", 60, []), ("=n", 90, []),
               ("Q", 30, []), ("?aI", 150, []), ("n", 60, []), ("@_loud", 70, []),
               ("i", 60, []), ("_", 100, [])]
    utt = canonicalize(read(write_segs(tmp_path / "x.segs", entries)), "ims_german")
    assert utt.phones() == ["_", "h", "a:", "b", "n", "?", "?", "aI", "n", "@", "i:", "_"]


def test_ims_german_segments_render_through_festvis_render(tmp_path):
    from festvis.render.probe import probe

    segs = write_segs(tmp_path / "guten tag.segs", GUTEN_TAG)
    out = tmp_path / "guten tag.mp4"
    proc = subprocess.run([sys.executable, "-m", "festvis", "render", str(segs),
                           "--phoneset", "ims_german", "-o", str(out), "--size", "96x72",
                           "--silent"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    info = probe(out)
    duration = sum(ms for _, ms, _ in GUTEN_TAG) / 1000
    assert info.n_frames == max(1, round(duration * 25))


def test_the_pho_festival_hands_to_mbrola_is_spoken_by_the_real_mbrola(tmp_path):
    # The .pho path IMS German takes, with Debian's MBROLA de2: de2 has no glottal stop "?"
    # (no t-?, ?-E ... diphones; IMS German runs "mbrola -e"), so the error names the line of
    # the first; with -e the wave lasts the .pho and the video made with it lasts the wave.
    import numpy as np
    from conftest import require_tool
    from scipy.io import wavfile

    from festvis.errors import InputError
    from festvis.render.probe import probe
    from festvis.tts import mbrola

    require_tool("mbrola", "MBROLA (Debian contrib/non-free: mbrola mbrola-de2)")
    pho = write_festival_pho(tmp_path / "utt0001.pho", GUTEN_TAG)
    first_t_glottal = 2 * next(i for i in range(1, len(GUTEN_TAG))
                               if GUTEN_TAG[i - 1][0] == "t" and GUTEN_TAG[i][0] == "?") + 1
    with pytest.raises(InputError, match=rf"utt0001\.pho:{first_t_glottal}: .* no diphone t-\?"):
        mbrola.synthesize(pho, "de2", tmp_path / "utt0001.wav")
    wav = mbrola.synthesize(pho, "de2", tmp_path / "utt0001.wav", ignore_missing_diphones=True)
    rate, samples = wavfile.read(wav)
    seconds = len(samples) / rate
    assert seconds == pytest.approx(sum(ms for _, ms, _ in GUTEN_TAG) / 1000, abs=0.012)
    a = GUTEN_TAG.index(("a:", 160, [(20, 135), (80, 120)]))
    a_start = sum(ms for _, ms, _ in GUTEN_TAG[:a]) / 1000
    middle = samples[int((a_start + 0.04) * rate):int((a_start + 0.12) * rate)] / 32768
    assert np.sqrt(np.mean(middle ** 2)) > 0.01  # "Tag" is heard where the .pho has its a:
    out = tmp_path / "utt0001.mp4"
    proc = subprocess.run([sys.executable, "-m", "festvis", "render", str(pho), "--phoneset",
                           "ims_german", "--audio", str(wav), "-o", str(out), "--size",
                           "64x48"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    info = probe(out)
    assert abs(info.n_frames / info.fps - seconds) <= 1 / info.fps
    assert abs(info.audio_samples / info.audio_rate - seconds) <= 1 / info.fps
