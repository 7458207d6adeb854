"""Batch manifests: reading CSV as spreadsheets write it and JSON Lines; resolving rows."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from festvis.batch.config import (
    Defaults,
    ItemConfig,
    RowFailure,
    default_seed,
    resolve_manifest,
)
from festvis.batch.layout import check_id
from festvis.batch.manifest import normalize_column, read_manifest
from festvis.errors import InputError


def _write(path: Path, data: bytes | str) -> Path:
    if isinstance(data, str):
        data = data.encode("utf-8")
    path.write_bytes(data)
    return path


def _resolve(path: Path, tmp_path: Path) -> list[ItemConfig | RowFailure]:
    return resolve_manifest(read_manifest(path), tmp_path / "out", Defaults())


def test_excel_csv_with_bom_crlf_quotes_and_semicolons(tmp_path):
    text = ('\ufeffID;Input;Head model;SNR (dB);noise;Notes\r\n'
            's1;"Guten Tag; wie geht es?";;-5;white;erste\r\n'
            '\r\n'
            ';;;;;\r\n'
            's2;"Zwei\r\nZeilen";;;;"mit ""Zitat"""\r\n'
            's3;Mama;;2,5;speech-shaped;\r\n')
    manifest = read_manifest(_write(tmp_path / "m.csv", text))
    assert manifest.format == "csv"
    assert [r.id for r in manifest.rows] == ["s1", "s2", "s3"]
    assert [r.line for r in manifest.rows] == [2, 5, 7]
    first, second, _third = manifest.rows
    assert first.values == {"id": "s1", "input": "Guten Tag; wie geht es?", "snr_db": "-5",
                            "noise": "white"}
    assert first.extra == {"Notes": "erste"}
    assert second.values["input"] == "Zwei\r\nZeilen"
    assert second.extra == {"Notes": 'mit "Zitat"'}
    assert manifest.extra_columns == ["Notes"]
    configs = resolve_manifest(manifest, tmp_path / "out")
    assert all(isinstance(c, ItemConfig) for c in configs)
    assert configs[0].snr_db == -5.0 and configs[0].noise == "white"
    assert configs[1].video.text == "Zwei\r\nZeilen"
    assert configs[2].snr_db == 2.5 and configs[2].noise == "speech-shaped"


def test_windows_1252_is_read_with_a_note(tmp_path):
    path = _write(tmp_path / "m.csv", "id,input\nb1,Bäcker über Öl\n".encode("cp1252"))
    manifest = read_manifest(path)
    assert manifest.rows[0].values["input"] == "Bäcker über Öl"
    assert manifest.notes and "Windows-1252" in manifest.notes[0]


def test_utf16_export(tmp_path):
    path = _write(tmp_path / "m.csv", "id\tinput\r\nx\tFüße\r\n".encode("utf-16"))
    assert read_manifest(path).rows[0].values == {"id": "x", "input": "Füße"}


def test_column_names_are_matched_loosely():
    assert normalize_column("Head model") == "head"
    assert normalize_column(" SNR (dB) ") == "snr_db"
    assert normalize_column("Audio-From") == "audio_from"
    assert normalize_column("Viseme map") == "viseme_map"


def test_typo_in_a_column_name_is_refused_with_its_line(tmp_path):
    path = _write(tmp_path / "m.csv", "# stimuli\nid,input,coarticulaton\nx,Hallo,spline\n")
    with pytest.raises(InputError) as info:
        read_manifest(path)
    assert info.value.line == 2 and "coarticulation" in str(info.value)
    assert str(path) in str(info.value)


def test_missing_required_column(tmp_path):
    with pytest.raises(InputError, match="needs the column"):
        read_manifest(_write(tmp_path / "m.csv", "id,text2\nx,Hallo\n"))


def test_empty_manifest(tmp_path):
    with pytest.raises(InputError, match="empty"):
        read_manifest(_write(tmp_path / "m.csv", "\r\n\r\n"))


def test_unclosed_quote_is_a_clear_error(tmp_path):
    path = _write(tmp_path / "m.csv", 'id,input\nx,"Hallo\n')
    with pytest.raises(InputError, match="malformed CSV"):
        read_manifest(path)


def test_too_many_cells_fails_that_row_only(tmp_path):
    path = _write(tmp_path / "m.csv", "id,input\na,Hallo,extra\nb,Tschüss,\n")
    configs = _resolve(path, tmp_path)
    assert isinstance(configs[0], RowFailure) and "3 cells" in configs[0].reason
    assert configs[0].line == 2
    assert isinstance(configs[1], ItemConfig)


def test_json_lines(tmp_path):
    rows = [{"id": "j1", "input": "Hallo", "size": [96, 72], "fps": 10, "seed": 7},
            {"id": "j2", "input": "Welt", "condition": "v", "extra_info": 3}]
    text = "\n".join(json.dumps(r) for r in rows) + "\n\n"
    manifest = read_manifest(_write(tmp_path / "m.jsonl", text))
    assert manifest.format == "jsonl" and manifest.extra_columns == ["extra_info"]
    first, second = resolve_manifest(manifest, tmp_path / "out")
    assert (first.width, first.height, first.fps, first.seed) == (96, 72, 10.0, 7)
    assert second.condition == "v" and second.audio is None
    assert second.extra == {"extra_info": "3"}


def test_json_lines_errors_name_the_line(tmp_path):
    path = _write(tmp_path / "m.jsonl", '{"id": "a", "input": "x"}\n{"id": "b",\n')
    with pytest.raises(InputError) as info:
        read_manifest(path)
    assert info.value.line == 2
    path = _write(tmp_path / "n.jsonl", '{"id": "a", "input": "x"}\n[1, 2]\n')
    configs = _resolve(path, tmp_path)
    assert isinstance(configs[1], RowFailure) and "JSON object" in configs[1].reason


@pytest.mark.parametrize("bad, why", [
    ("../escape", "would write outside the output directory"),
    ("/etc/passwd", "is an absolute path"),
    ("a/../../b", "contains '..' or '.'"),
    ("a/./b", "contains '..' or '.'"),
    (".hidden", "each part must start with a letter or digit"),
    ("a\\b", "contains a backslash; use '/' for sub-folders"),
    ("C:stuff", "is an absolute path"),  # a Windows drive
    ("", "the id is empty"),
    ("a//b", "each part must start with a letter or digit"),
    ("ok/", "each part must start with a letter or digit"),
    ("x y", "contain only letters, digits"),
])
def test_ids_that_leave_outdir_are_refused(tmp_path, bad, why):
    reason = check_id(bad, tmp_path)
    assert reason is not None and why in reason
    assert bad == "" or repr(bad) in reason  # the id is named as written


@pytest.mark.parametrize("good", ["s01", "list1/s01", "Bär_2.v", "a-b"])
def test_good_ids(tmp_path, good):
    assert check_id(good, tmp_path) is None


def test_id_through_a_symlink_out_of_outdir_is_refused(tmp_path):
    outdir = tmp_path / "out"
    outdir.mkdir()
    (outdir / "link").symlink_to(tmp_path)
    reason = check_id("link/x", outdir)
    assert reason is not None and "link" in reason and "outside" in reason


def test_row_failures_keep_the_others(tmp_path):
    text = ("id,input,noise,snr_db,condition,audio_from,size,fps,seed,tts\n"
            "ok1,Hallo,,,,,,,,\n"
            "../bad,Hallo,,,,,,,,\n"
            "OK1,Hallo,,,,,,,,\n"
            "n1,Hallo,white,,,,,,,\n"
            "n2,Hallo,,5,,,,,,\n"
            "n3,Hallo,white,5,v,,,,,\n"
            "n4,Hallo,pink.wav,5,,,,,,\n"
            "f1,Hallo,white,abc,,,,,,\n"
            "f2,Hallo,,,,,95x72,,,\n"
            "f3,Hallo,,,,,,0,,\n"
            "f4,Hallo,,,,,,,-1,\n"
            "f5,Hallo,,,,,,,,google\n"
            "x1,Hallo,,,,nobody,,,,\n"
            "x2,Hallo,,,,n1,,,,\n"
            "x3,Hallo,,,v,ok1,,,,\n"
            "x4,missing.TextGrid,,,,,,,,\n"
            "good,Hallo,white,-3,a,,96x72,12.5,42,espeak\n")
    path = _write(tmp_path / "m.csv", text)
    configs = _resolve(path, tmp_path)
    reasons = {c.id: c.reason for c in configs if isinstance(c, RowFailure)}
    assert set(reasons) == {"../bad", "OK1", "n1", "n2", "n3", "n4", "f1", "f2", "f3", "f4",
                            "f5", "x1", "x2", "x3", "x4"}
    assert "outside" in reasons["../bad"]
    assert "line 2" in reasons["OK1"]
    assert "snr_db" in reasons["n1"] and "no noise" in reasons["n2"]
    assert "silent video" in reasons["n3"] and "no such file" in reasons["n4"]
    assert "expected a number" in reasons["f1"] and "even" in reasons["f2"]
    assert "fps" in reasons["f3"] and "seed" in reasons["f4"] and "tts" in reasons["f5"]
    assert "no row" in reasons["x1"] and "(line 5) is invalid" in reasons["x2"]
    assert "condition av" in reasons["x3"] and "no such file" in reasons["x4"]
    good = [c for c in configs if isinstance(c, ItemConfig)]
    assert [c.id for c in good] == ["ok1", "good"]
    g = good[1]
    assert (g.condition, g.noise, g.snr_db, g.width, g.height, g.fps, g.seed) == \
        ("a", "white", -3.0, 96, 72, 12.5, 42)
    failure = next(c for c in configs if isinstance(c, RowFailure) and c.id == "f1")
    assert failure.where == f"{path}:9"


def test_audio_from_uses_the_other_rows_source(tmp_path):
    path = _write(tmp_path / "m.csv", "id,input,audio_from\nba,Ba,\nga,Ga,ba\n")
    ba, ga = _resolve(path, tmp_path)
    assert ga.audio == ba.video and ga.video.text == "Ga" and ga.audio_from == "ba"
    assert ba.audio == ba.video


def test_inputs_text_files_and_prefixes(tmp_path):
    (tmp_path / "words.txt").write_text("Guten\n  Morgen\n", encoding="utf-8")
    (tmp_path / "x.TextGrid").write_text("not read yet", encoding="utf-8")
    (tmp_path / "x.wav").write_bytes(b"RIFF")
    text = ("id,input,audio\n"
            "t1,words.txt,\n"
            "t2,text:a/b.lab,\n"
            "t3,file:x.TextGrid,x.wav\n"
            "t4,Es ist 3.5 Grad.,\n"
            "t5,Hallo,x.wav\n")
    t1, t2, t3, t4, t5 = _resolve(_write(tmp_path / "m.csv", text), tmp_path)
    assert t1.video.kind == "text" and t1.video.text == "Guten Morgen"
    assert t1.video.written == "words.txt"
    assert t2.video.kind == "text" and t2.video.text == "a/b.lab"
    assert t3.video.kind == "file" and t3.video.audio_path == str((tmp_path / "x.wav").resolve())
    assert t4.video.kind == "text"
    assert isinstance(t5, RowFailure) and "audio" in t5.reason


def test_config_hash_tracks_contents_not_locations(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "words.txt").write_text("Hallo", encoding="utf-8")
    text = "id,input,noise,snr_db\nx,words.txt,white,0\n"
    path = _write(tmp_path / "a" / "m.csv", text)
    first = _resolve(path, tmp_path)[0]
    moved = tmp_path / "b"
    (tmp_path / "a").rename(moved)
    second = _resolve(moved / "m.csv", tmp_path)[0]
    assert first.config_hash == second.config_hash
    (moved / "words.txt").write_text("Hallo!", encoding="utf-8")
    third = _resolve(moved / "m.csv", tmp_path)[0]
    assert third.config_hash != first.config_hash
    _write(moved / "m.csv", "id,input,noise,snr_db\nx,words.txt,white,1\n")
    assert _resolve(moved / "m.csv", tmp_path)[0].config_hash != third.config_hash


def test_default_seed_follows_the_id(tmp_path):
    path = _write(tmp_path / "m.csv", "id,input\nx,Hallo\ny,Hallo\n")
    x, y = _resolve(path, tmp_path)
    assert x.seed == default_seed("x") and y.seed == default_seed("y") and x.seed != y.seed
    assert ItemConfig.from_dict(x.to_dict()) == x
    assert ItemConfig.from_dict(x.to_dict()).config_hash == x.config_hash


def test_a_second_batch_on_the_same_outdir_is_refused(tmp_path):
    from festvis.batch.layout import batch_lock
    from festvis.errors import UsageError

    with batch_lock(tmp_path):
        second = batch_lock(tmp_path)
        with pytest.raises(UsageError, match="another festvis batch"):
            second.__enter__()
    with batch_lock(tmp_path):  # released
        pass


def test_command_line_defaults_are_checked(tmp_path):
    path = _write(tmp_path / "m.csv", "id,input\nx,Hallo\n")
    manifest = read_manifest(path)
    for defaults, word in ((Defaults(antialias="bogus"), "antialias"),
                           (Defaults(phoneset="klingon"), "phone set"),
                           (Defaults(unknown="ignore"), "unknown"),
                           (Defaults(view="top"), "view"),
                           (Defaults(coarticulation="magic"), "coarticulation"),
                           (Defaults(backend="povray"), "backend")):
        (failure,) = resolve_manifest(manifest, tmp_path / "out", defaults)
        assert isinstance(failure, RowFailure) and word in failure.reason
    (ok,) = resolve_manifest(manifest, tmp_path / "out", Defaults(antialias="none",
                                                                  view="profile"))
    assert ok.antialias == "none" and ok.view == "profile"
    assert ok.config_hash != resolve_manifest(manifest, tmp_path / "out")[0].config_hash


@pytest.mark.parametrize("option", [["--view", "top"], ["--size", "95x72"], ["--fps", "0"],
                                    ["--map", "nomap"], ["--tts", "google"],
                                    ["--coarticulation", "magic"], ["--head", "nope.npz"],
                                    ["--phoneset", "klingon"], ["--antialias", "ssaa"]])
def test_bad_command_line_defaults_stop_before_anything_is_written(tmp_path, capsys, option):
    from festvis.cli import main

    path = _write(tmp_path / "m.csv", "id,input\nx,Hallo\n")
    assert main(["batch", str(path), "-o", str(tmp_path / "out"), *option]) == 2
    err = capsys.readouterr().err
    assert err.startswith("festvis: error:") and option[0] in err and len(err.splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_a_file_name_the_system_refuses_fails_that_row_only(tmp_path):
    """Found by scripts/fuzz_formats.py: a noise cell of 300 characters made Path.is_file
    raise OSError (file name too long) out of the resolver."""
    long_name = "{" * 300
    path = _write(tmp_path / "m.csv", f"id,input,noise\na,Hallo,{long_name}\nb,Oma,\n")
    configs = _resolve(path, tmp_path)
    assert isinstance(configs[0], RowFailure) and configs[0].line == 2
    assert "noise" in configs[0].reason and "file name too long" in configs[0].reason
    assert isinstance(configs[1], ItemConfig)


def test_a_file_cell_with_a_nul_character_fails_that_row_only(tmp_path):
    """Found by scripts/fuzz_formats.py: os.stat raises ValueError for a NUL in a name."""
    path = _write(tmp_path / "m.csv", "id,input,noise\na,Hallo,x\0y.wav\nb,Oma,\n")
    configs = _resolve(path, tmp_path)
    assert isinstance(configs[0], RowFailure) and "NUL" in configs[0].reason
    assert isinstance(configs[1], ItemConfig)
