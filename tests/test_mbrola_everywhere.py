"""MBROLA wherever a .pho goes: render from a pipe, compare with its speech, the hint."""

from __future__ import annotations

import json
import shlex
import subprocess
import sys

from conftest import require_tool

from festvis.cli import main
from festvis.render.probe import probe

PROGRAM = f"{shlex.quote(sys.executable)} -m festvis"
TINY = ["--size", "32x24", "--fps", "5"]


def _sh(cmd: str) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, shell=True, capture_output=True, timeout=300, check=False)


def test_espeak_pho_piped_into_render_with_mbrola(tmp_path):
    require_tool("espeak-ng", "espeak-ng writes the .pho (apt: espeak-ng)")
    require_tool("mbrola", "the MBROLA synthesizer (apt: mbrola mbrola-de1)")
    out = tmp_path / "piped.mp4"
    pho = tmp_path / "guten.pho"
    made = _sh(f"espeak-ng -v mb-de1 -q --pho 'Guten Tag' > {shlex.quote(str(pho))}")
    assert made.returncode == 0 and pho.stat().st_size > 0, made.stderr
    proc = _sh(f"espeak-ng -v mb-de1 -q --pho 'Guten Tag' | {PROGRAM} render - --mbrola de1 "
               f"-o {shlex.quote(str(out))} {' '.join(TINY)}")
    assert proc.returncode == 0, proc.stderr
    err = proc.stderr.decode()
    assert "audio: MBROLA voice de1 speaking standard input" in err
    info = probe(out)
    assert info.audio_rate == 16000
    # the same .pho from a file gives the same length of speech
    again = tmp_path / "file.mp4"
    assert main(["render", str(pho), "--mbrola", "de1", "-o", str(again), *TINY]) == 0
    assert abs(probe(again).audio_duration - info.audio_duration) < 0.01


def test_an_error_in_piped_pho_names_standard_input(tmp_path):
    require_tool("mbrola", "the MBROLA synthesizer (apt: mbrola mbrola-de1)")
    proc = _sh(f"printf '_ 50\\nQQQ 80\\n_ 50\\n' | {PROGRAM} render - --mbrola de1 "
               f"-o {shlex.quote(str(tmp_path / 'x.mp4'))}")
    assert proc.returncode == 2
    err = proc.stderr.decode().strip().splitlines()
    assert len(err) == 1 and err[0].startswith("festvis: error: <stdin>:2: "), err
    assert "stdin.pho" not in err[0]
    assert not (tmp_path / "x.mp4").exists()


def test_compare_speaks_the_pho_with_mbrola(tmp_path, capsys):
    require_tool("mbrola", "the MBROLA synthesizer (apt: mbrola mbrola-de1)")
    report = tmp_path / "report"
    assert main(["compare", "tests/data/mama.pho", "--mbrola", "de1", "-o", str(report),
                 "--size", "32x24", "--fps", "5", "--analysis-fps", "50"]) == 0
    err = capsys.readouterr().err
    assert "audio: MBROLA voice de1 speaking tests/data/mama.pho" in err
    assert probe(report / "compare.mp4").audio_rate == 16000
    # the plots show MBROLA's waveform above the panels
    assert "<!-- sound -->" in (report / "plots" / "parameters.svg").read_text()
    assert "mama" in json.dumps(json.loads((report / "report.json").read_text())["notes"])


def test_render_pho_without_audio_suggests_mbrola(tmp_path, capsys):
    lone = tmp_path / "lone.pho"
    lone.write_text("_ 50\nm 80\na: 150\n_ 50\n")
    assert main(["render", str(lone), "-o", str(tmp_path / "v.mp4"), *TINY]) == 0
    err = capsys.readouterr().err
    assert "--mbrola VOICE (de1, de2 ...) would speak this .pho" in err
    assert "no --audio WAV given" in err
