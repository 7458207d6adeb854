"""Bounded memory and one-line errors for hostile inputs (issue 18, items 2, 7 and 9)."""

from __future__ import annotations

import io
import json
import os
import zipfile
from pathlib import Path

import numpy as np
import pytest
from _forked import limit_memory, one_error_line, run_forked

from festvis.cli import main
from festvis.errors import FestvisError, InputError, ModelError
from festvis.fileio import SIZE_LIMITS, read_input_bytes
from festvis.model.corpus_io import write_corpus

DATA = Path(__file__).parent / "data"


# -- 2. non-regular files, size limits, bounded .npz ---------------------------------------

@pytest.mark.parametrize("command", [["segments"], ["curves"]])
def test_dev_zero_as_input_is_refused_in_bounded_memory(command, capsys):
    def body() -> str:
        status = main([*command, "/dev/zero"])
        return f"status {status}"

    report = run_forked(body, limit_memory(400 * 1024 * 1024))
    assert report == "status 2", report


def test_dev_zero_message(capsys):
    assert main(["segments", "/dev/zero"]) == 2
    assert "not a regular file" in one_error_line(capsys.readouterr().err)


def test_a_fifo_is_refused(tmp_path, capsys):
    fifo = tmp_path / "in.pho"
    os.mkfifo(fifo)
    assert main(["segments", str(fifo)]) == 2
    assert "not a regular file" in one_error_line(capsys.readouterr().err)


def test_size_limit_is_checked_before_reading(tmp_path, monkeypatch):
    big = tmp_path / "big.pho"
    with open(big, "wb") as fh:  # sparse: large on paper, nothing to read
        fh.truncate(SIZE_LIMITS["segmentation"] + 1)
    with pytest.raises(InputError, match="MiB"):
        read_input_bytes(big)


def test_standard_input_is_read_with_the_limit(monkeypatch):
    import sys

    class Endless:
        def read(self, n: int) -> bytes:
            return b"a" * n

    monkeypatch.setattr(sys, "stdin", type("S", (), {"buffer": Endless()})())
    with pytest.raises(InputError, match="MiB"):
        read_input_bytes("-")


def _corpus(tmp_path: Path) -> Path:
    from test_model_corpus_io import _small_corpus

    write_corpus(_small_corpus(), tmp_path / "corpus")
    return tmp_path / "corpus"


def test_corpus_triangles_naming_dev_zero(tmp_path, capsys):
    d = _corpus(tmp_path)
    toml = d / "corpus.toml"
    toml.write_text(toml.read_text() + 'triangles = "/dev/zero"\n')

    def body() -> str:
        return f"status {main(['build-model', str(d), '-o', str(tmp_path / 'm.npz')])}"

    assert run_forked(body, limit_memory(400 * 1024 * 1024)) == "status 2"


def _npz(members: dict[str, bytes]) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    return buf.getvalue()


def _npy_header(shape: tuple, dtype: str = "<f8") -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": dtype, "fortran_order": False,
                                               "shape": shape})
    return buf.getvalue()


def _model_arrays() -> dict[str, np.ndarray]:
    from festvis.model import load_model
    from festvis.model.modelfile import model_to_arrays

    return {k: np.asarray(v) for k, v in model_to_arrays(load_model(None)).items()}


def _write_model(path: Path, arrays: dict[str, np.ndarray]) -> Path:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    path.write_bytes(buf.getvalue())
    return path


def test_npz_with_a_huge_declared_shape_is_refused_before_allocation(tmp_path):
    arrays = _model_arrays()
    path = tmp_path / "huge.npz"
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    with zipfile.ZipFile(buf, "a") as zf:  # replace nothing: add a claim of 24 TB
        pass
    members = {}
    with zipfile.ZipFile(io.BytesIO(buf.getvalue())) as zf:
        for n in zf.namelist():
            members[n] = zf.read(n)
    members["mean.npy"] = _npy_header((10**12, 3)) + b"\0" * 64
    path.write_bytes(_npz(members))

    def body() -> str:
        from festvis.model import load_model

        try:
            load_model(path)
        except ModelError as exc:
            return f"ModelError: {exc}"
        return "loaded"

    report = run_forked(body, limit_memory(400 * 1024 * 1024))
    assert report.startswith("ModelError:") and "mean.npy" in report, report


def test_a_deflate_bomb_is_refused(tmp_path):
    path = tmp_path / "bomb.npz"
    zeros = b"\0" * (SIZE_LIMITS["model"] + 1024)
    path.write_bytes(_npz({"format.npy": _npy_header((len(zeros),), "|u1") + zeros}))
    assert path.stat().st_size < 2 * 1024 * 1024
    with pytest.raises(ModelError, match="decompress"):
        from festvis.model import load_model

        load_model(path)


@pytest.mark.parametrize("change, message", [
    (lambda a: a.update(format_version=np.array("1")), "format_version"),
    (lambda a: a.update(format_version=np.array([1, 2])), "format_version"),
    (lambda a: a.update(mean=np.full(a["mean"].shape, "x")), "mean must be numbers"),
    (lambda a: a.update(viseme_labels=np.array([], dtype="<U2"),
                        viseme_alpha=np.zeros((0, 6)), rms_error_mm=np.zeros(0)), "no visemes"),
    (lambda a: a.update(metadata=np.array("[" * 100_000 + "]" * 100_000)), "nested"),
    # found by scripts/fuzz_formats.py (seed 18009061): str() of every row of a large
    # 2-D array took minutes; names must be a 1-D array of strings
    (lambda a: a.update(viseme_labels=np.zeros((2000, 3000), dtype=np.float32)),
     "viseme_labels must be a list of names"),
    (lambda a: a.update(metadata=np.zeros(3)), "metadata must be a JSON text"),
])
def test_malformed_model_members_are_one_line(tmp_path, capsys, change, message):
    arrays = _model_arrays()
    change(arrays)
    path = _write_model(tmp_path / "bad.npz", arrays)
    assert main(["model", "info", str(path)]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert message in line and str(path) in line


def test_a_member_that_is_not_npy(tmp_path, capsys):
    path = tmp_path / "m.npz"
    path.write_bytes(_npz({"format.txt": b"festvis-model"}))
    assert main(["model", "info", str(path)]) == 2
    assert "not a .npy" in one_error_line(capsys.readouterr().err)


# -- 7. corpus, TOML, JSON, PNG ------------------------------------------------------------

def test_corpus_coordinates_of_1e308(tmp_path, capsys):
    d = _corpus(tmp_path)
    (d / "triangles.csv").unlink(missing_ok=True)
    vis = d / "visemes.csv"
    lines = vis.read_text().splitlines()
    head = lines[0].split(",")
    for i in range(1, len(lines)):
        row = lines[i].split(",")
        if len(row) == len(head):
            row[head.index("x")] = "1e308"
            lines[i] = ",".join(row)
            break
    vis.write_text("\n".join(lines) + "\n")
    assert main(["build-model", str(d), "-o", str(tmp_path / "m.npz")]) == 2
    assert "visemes.csv" in one_error_line(capsys.readouterr().err)
    assert not (tmp_path / "m.npz").exists()


def test_corpus_toml_nested_thousands_deep(tmp_path, capsys):
    d = _corpus(tmp_path)
    toml = d / "corpus.toml"
    toml.write_text(toml.read_text() + "deep = " + "[" * 5000 + "]" * 5000 + "\n")
    assert main(["build-model", str(d), "-o", str(tmp_path / "m.npz")]) == 2
    assert "nested too deeply" in one_error_line(capsys.readouterr().err)


def test_landmark_json_nested_thousands_deep(tmp_path):
    from festvis.individualize.landmarks import read_landmarks

    p = tmp_path / "lm.json"
    p.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(FestvisError, match="nested too deeply"):
        read_landmarks(p)


def test_a_png_claiming_20000_by_20000_pixels(tmp_path):
    import struct
    import zlib

    from festvis.individualize.photos import read_photo

    def chunk(kind: bytes, data: bytes) -> bytes:
        return (struct.pack(">I", len(data)) + kind + data
                + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))

    header = struct.pack(">IIBBBBB", 20000, 20000, 8, 2, 0, 0, 0)
    png = (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header)
           + chunk(b"IDAT", zlib.compress(b"\0" * 1000)) + chunk(b"IEND", b""))
    p = tmp_path / "front.png"
    p.write_bytes(png)
    with pytest.raises(InputError, match=r"too large|20000x20000"):
        read_photo(p)


# -- 9. a config naming a system file does not print it ------------------------------------

def test_a_corpus_naming_a_system_file_does_not_quote_it(tmp_path, capsys):
    d = _corpus(tmp_path)
    secret = tmp_path / "secret.txt"
    secret.write_text("root:x:0:0:s3cr3t-content\n")
    toml = d / "corpus.toml"
    text = toml.read_text()
    toml.write_text(text.replace('visemes = "visemes.csv"', f'visemes = "{secret}"')
                    if 'visemes = "visemes.csv"' in text else text + f'visemes = "{secret}"\n')
    assert main(["build-model", str(d), "-o", str(tmp_path / "m.npz")]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert "root:x" not in line and "s3cr3t" not in line and "secret.txt" in line


# -- 7. annotate -----------------------------------------------------------------------------

def test_annotate_token_with_a_non_ascii_character_and_a_deep_body(tmp_path):
    import http.client

    from PIL import Image
    from test_annotate import _server

    from festvis.model import load_model

    paths = []
    for name in ("front.png", "profile.png"):
        Image.new("RGB", (64, 80), (90, 110, 140)).save(tmp_path / name)
        paths.append(tmp_path / name)
    out = tmp_path / "lm.json"
    with _server(load_model(), paths, out) as srv:
        def post(token: bytes, body: bytes) -> tuple[int, dict]:
            conn = http.client.HTTPConnection("127.0.0.1", srv.port, timeout=10)
            conn.putrequest("POST", "/api/save")
            conn.putheader("X-Festvis-Token", token)
            conn.putheader("Content-Length", str(len(body)))
            conn.endheaders(body)
            resp = conn.getresponse()
            data = json.loads(resp.read())
            conn.close()
            return resp.status, data

        status, data = post("ä".encode("latin-1"), b"{}")
        assert status == 403 and data["error"] == "bad session token"
        status, data = post(srv.token.encode(), b"[" * 100_000 + b"]" * 100_000)
        assert status == 400 and "nested" in data["error"]
        conn = http.client.HTTPConnection("127.0.0.1", srv.port, timeout=10)
        conn.request("GET", "/api/config")  # the server survived both
        assert conn.getresponse().status == 200
        conn.close()
    assert not out.exists()


# -- 9. smaller ----------------------------------------------------------------------------

def test_a_jsonl_cell_holding_a_list_or_object_is_refused(tmp_path):
    from festvis.batch.manifest import read_manifest

    path = tmp_path / "m.jsonl"
    path.write_text('{"id": "a", "input": ["a"]}\n{"id": "b", "input": {"x": 1}}\n'
                    '{"id": "c", "input": "Hallo"}\n')
    rows = read_manifest(path).rows
    assert "JSON list" in rows[0].error and "JSON object" in rows[1].error
    assert rows[2].error is None and rows[2].values["input"] == "Hallo"


def test_one_bad_byte_in_a_utf8_textgrid_stops_with_its_position(tmp_path, capsys):
    from festvis.readers import read

    tg = tmp_path / "x.TextGrid"
    good = main(["-q", "curves", str(DATA / "mama.pho"), "-o", str(tmp_path / "c.csv"),
                 "--textgrid", str(tg)])
    assert good == 0
    lines = tg.read_bytes().split(b"\n")
    k = next(i for i, ln in enumerate(lines) if b'text = "' in ln)
    lines[k] = lines[k].replace(b'text = "', 'text = "Grüße '.encode() + b"\xff")
    tg.write_bytes(b"\n".join(lines))
    with pytest.raises(InputError) as info:
        read(tg)
    assert info.value.line == k + 1 and "0xff" in str(info.value)
    # a file wholly in Latin-1 (as Festival's German voices write) is still read
    pho = tmp_path / "latin.pho"
    pho.write_bytes("; Grüße\n_ 100\na 100\n_ 100\n".encode("latin-1"))
    assert read(pho).notes[0] == "decoded as iso-8859-1"


def test_festival_crash_names_the_signal_and_the_text(tmp_path):
    from festvis.errors import ToolError
    from festvis.tts.festival import run_festival

    fake = tmp_path / "festival"
    fake.write_text("#!/bin/sh\nkill -SEGV $$\n")
    fake.chmod(0o755)
    with pytest.raises(ToolError) as info:
        (tmp_path / "work").mkdir()
        run_festival("Guten Tag", tmp_path / "work", program=str(fake))
    message = str(info.value)
    assert "crashed (SIGSEGV)" in message and "'Guten Tag'" in message
    assert not message.rstrip().endswith(":")


def test_jsonl_nested_thousands_deep_is_one_line(tmp_path):
    from festvis.batch.manifest import read_manifest

    path = tmp_path / "m.jsonl"
    path.write_text('{"id": "a", "input": ' + "[" * 100_000 + "]" * 100_000 + "}\n")
    with pytest.raises(InputError, match="nested too deeply"):
        read_manifest(path)


def test_a_textgrid_count_of_infinity_is_an_input_error():
    """Found by scripts/fuzz_formats.py (seed 18004369): a count of 1e400 raised
    OverflowError in int()."""
    from festvis.readers import parse_text
    from festvis.readers._text import decode

    for count in (b"1e400", b"nan", b"-nan", b"inf"):
        text = (b'File type = "ooTextFile"\nObject class = "TextGrid"\n\nxmin = 0\nxmax = 1\n'
                b"tiers? <exists>\nsize = " + count + b"\nitem []:\n")
        with pytest.raises(InputError):
            parse_text(decode(text, "x.TextGrid"), "textgrid")


def test_an_npy_header_numpy_cannot_tokenize_is_a_model_error(tmp_path):
    """Found by scripts/fuzz_formats.py (model-npz, seed 19009068): a header with a
    non-ASCII character and an unclosed bracket made NumPy's header parser raise
    tokenize.TokenError, which escaped as a traceback."""
    header = b"{'descr': '<f8', 'fortran_order': False, 'shape': (3,\xc2\xb2"
    header += b" " * (-(10 + len(header) + 1) % 64) + b"\n"
    member = b"\x93NUMPY\x01\x00" + len(header).to_bytes(2, "little") + header + b"\0" * 24
    path = tmp_path / "bad.npz"
    path.write_bytes(_npz({"mean.npy": member}))
    from festvis.model import load_model

    with pytest.raises(ModelError, match=r"bad\.npz.*cannot read it as \.npz"):
        load_model(path)
