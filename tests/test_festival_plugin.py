"""The Festival plugin festvis.scm, run inside real Festival (festival --tts, -b, text2wave)."""

from __future__ import annotations

import os
import subprocess
import sys
import wave
from pathlib import Path

import pytest
from conftest import require_tool

from festvis.commands.festival_plugin import snippet
from festvis.readers import read
from festvis.tts.festival import plugin_path, scheme_string

# Festival plays audio in --tts mode and after SayText; tests make playing a no-op.
SILENT_AUDIO = ("(Parameter.set 'Audio_Method 'Audio_Command)\n"
                "(Parameter.set 'Audio_Command \"true\")\n")
PROGRAM = (sys.executable, "-m", "festvis")


@pytest.fixture
def festival_env(tmp_path: Path) -> dict[str, str]:
    """An environment whose HOME (and so ~/.festivalrc) is a fresh temporary directory."""
    require_tool("festival")
    home = tmp_path / "home"
    home.mkdir()
    (home / ".festivalrc").write_text(SILENT_AUDIO)
    return dict(os.environ, HOME=str(home))


def test_a_dir_that_is_a_file_is_refused(tmp_path, capsys):
    from festvis.cli import main

    taken = tmp_path / "out"
    taken.write_text("")
    assert main(["festival-plugin", "--dir", str(taken)]) == 2
    captured = capsys.readouterr()
    assert "exists and is not a directory" in captured.err and captured.out == ""


def run(cmd: list[str], env: dict[str, str], **kw) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, env=env, capture_output=True, timeout=120, check=False, **kw)


def frames(path: Path) -> tuple[int, int]:
    with wave.open(str(path), "rb") as w:
        return w.getnframes(), w.getframerate()


def wave_data(path: Path) -> bytes:
    with wave.open(str(path), "rb") as w:
        return w.readframes(w.getnframes())


def test_festival_plugin_path_command():
    out = subprocess.run([*PROGRAM, "festival-plugin", "--path"], capture_output=True,
                         text=True, check=True).stdout.strip()
    assert Path(out) == plugin_path()
    assert Path(out).is_file()
    assert "(define (festvis.install dir)" in Path(out).read_text()


def test_festival_tts_with_festivalrc_saves_every_utterance(festival_env, tmp_path):
    # ~/.festivalrc is loaded *before* Festival selects its default voice (which resets
    # after_synth_hooks), so this also proves the hook survives a later voice selection.
    out = tmp_path / "out dir"
    rc = Path(festival_env["HOME"]) / ".festivalrc"
    rc.write_text(SILENT_AUDIO + snippet(out, program=PROGRAM))
    text = tmp_path / "my text.txt"
    text.write_text("Bob will pay. Mama made maps.\n")
    proc = run(["festival", "--tts", str(text)], festival_env)
    assert proc.returncode == 0, proc.stderr
    names = sorted(p.name for p in out.iterdir())
    assert names == ["utt.run", "utt0001.segs", "utt0001.utt", "utt0001.wav",
                     "utt0002.segs", "utt0002.utt", "utt0002.wav"]
    words = []
    for i in (1, 2):
        segs = read(out / f"utt000{i}.segs")
        n, rate = frames(out / f"utt000{i}.wav")
        assert segs.segments[0].label == "pau"
        # The wave covers the segments: it ends within 100 ms after the last one.
        assert segs.end <= n / rate <= segs.end + 0.1
        words += [w.text.lower() for w in read(out / f"utt000{i}.utt").words]
    assert words == ["bob", "will", "pay", "mama", "made", "maps"]


def test_batch_script_keeps_voice_hooks_and_user_hooks(festival_env, tmp_path):
    # install, then select the voice (which resets the hooks and sets kal's rescale),
    # then add a hook of the user's own: all three must run.
    out = tmp_path / "segs"
    marker = tmp_path / "user hook ran"
    text = tmp_path / "more text.txt"
    text.write_text("Mama made maps.\n")
    script = tmp_path / "say.scm"
    script.write_text(
        f"(load {scheme_string(str(plugin_path()))})\n"
        f"(festvis.install {scheme_string(str(out))})\n"
        "(voice_kal_diphone)\n"
        "(define (my_hook utt) (let ((fd (fopen "
        f"{scheme_string(str(marker))} \"w\"))) (format fd \"yes\\n\") (fclose fd)) utt)\n"
        "(set! after_synth_hooks (list after_synth_hooks my_hook))\n"
        "(set! u (SayText \"Bob paid me.\"))\n"
        f"(utt.save.wave u {scheme_string(str(tmp_path / 'direct.wav'))} 'riff)\n"
        f"(tts {scheme_string(str(text))} nil)\n"
        "(format t \"installed=%l\\n\" (festvis.installed))\n"
    )
    proc = run(["festival", "-b", str(script)], festival_env)
    assert proc.returncode == 0, proc.stderr
    assert b"installed=t" in proc.stdout
    assert marker.read_text() == "yes\n"
    # The saved wave is the wave Festival produced, after the voice's own rescale hook.
    assert wave_data(out / "utt0001.wav") == wave_data(tmp_path / "direct.wav")
    assert read(out / "utt0001.segs").labels()[:3] == ["pau", "b", "aa"]
    assert read(out / "utt0002.segs").labels()[:3] == ["pau", "m", "aa"]  # from (tts FILE)


def test_text2wave_eval_joined_stream_matches_the_joined_wave(festival_env, tmp_path):
    out = tmp_path / "parts"
    stream = tmp_path / "all.segs"
    text = tmp_path / "in.txt"
    text.write_text("Mama bought a map. Papa paid.\n")
    joined = tmp_path / "spoken.wav"
    proc = run(["text2wave", str(text), "-o", str(joined),
                "-eval", str(plugin_path()),
                "-eval", f"(festvis.install {scheme_string(str(out))})",
                "-eval", f"(festvis.stream {scheme_string(str(stream))})"], festival_env)
    assert proc.returncode == 0, proc.stderr
    parts = sorted(out.glob("utt*.wav"))
    assert len(parts) == 2
    # text2wave's wave is exactly the per-utterance waves one after the other.
    assert wave_data(joined) == b"".join(wave_data(p) for p in parts)
    all_segs = read(stream)
    offset, expected = 0.0, []
    for p in parts:
        n, rate = frames(p)
        expected += [(s.label, s.end + offset) for s in read(p.with_suffix(".segs")).segments]
        offset += n / rate
    assert [s.label for s in all_segs.segments] == [e[0] for e in expected]
    for seg, (_, end) in zip(all_segs.segments, expected, strict=True):
        assert seg.end == pytest.approx(end, abs=2e-4)
    n, rate = frames(joined)
    assert n / rate - 0.1 < all_segs.end <= n / rate


def test_text2wave_to_stdout_stays_a_clean_wave(festival_env, tmp_path):
    # The plugin never writes to standard output: `text2wave -o -` remains a valid wave.
    text = tmp_path / "in.txt"
    text.write_text("Bob.\n")
    ref = run(["text2wave", str(text)], festival_env)  # the same, without the plugin
    assert ref.returncode == 0
    proc = run(["text2wave", str(text), "-eval", str(plugin_path()),
                "-eval", f"(festvis.install {scheme_string(str(tmp_path / 'o'))})",
                "-eval", "(set! festvis_verbose t)"], festival_env)
    assert proc.returncode == 0
    assert proc.stdout[:4] == b"RIFF" and len(proc.stdout) > 1000
    assert proc.stdout == ref.stdout
    assert b"festvis: " in proc.stderr  # the verbose line went to standard error


def test_stream_to_stdout_is_a_segment_file(festival_env, tmp_path):
    proc = run(["festival", "-b", str(plugin_path()), "(festvis.install nil)",
                "(festvis.stream \"-\")", "(utt.synth (Utterance Text \"Bob.\"))"],
               festival_env)
    assert proc.returncode == 0, proc.stderr
    (tmp_path / "from_stdout.segs").write_bytes(proc.stdout)
    utt = read(tmp_path / "from_stdout.segs")
    assert utt.format == "festival-segs"
    assert utt.labels() == ["pau", "b", "aa", "b", "pau"]


def test_failing_render_is_reported_once_and_festival_goes_on(festival_env, tmp_path):
    text = tmp_path / "in.txt"
    text.write_text("Bob paid.\n")
    ref = run(["text2wave", str(text), "-o", str(tmp_path / "ref.wav")], festival_env)
    assert ref.returncode == 0
    out = tmp_path / "parts"
    cfg = tmp_path / "cfg.scm"
    cfg.write_text(snippet(out, render=True, program=PROGRAM,
                           render_args=("--size", "0x0")))
    proc = run(["text2wave", str(text), "-o", str(tmp_path / "spoken.wav"),
                "-eval", str(cfg)], festival_env)
    stderr = proc.stderr.decode("latin-1")
    assert proc.returncode == 0, stderr
    # Festival's own output is complete and unchanged ...
    assert (tmp_path / "spoken.wav").read_bytes() == (tmp_path / "ref.wav").read_bytes()
    # ... the segments and wave of the utterance are kept, and no video was left ...
    assert sorted(p.name for p in out.iterdir()) == ["utt.run", "utt0001.segs",
                                                    "utt0001.utt", "utt0001.wav"]
    # ... and the failure was printed once: festvis's own error line and one note.
    assert stderr.count("0x0") == 1, stderr
    assert stderr.count("festvis: error:") == 1, stderr
    assert stderr.count("rendering ") == 1
    assert "Festival goes on" in stderr


def test_unwritable_output_directory_never_stops_synthesis(festival_env, tmp_path):
    (tmp_path / "a file").write_text("not a directory")
    bad = tmp_path / "a file" / "sub"
    text = tmp_path / "in.txt"
    text.write_text("Bob paid. Mama made maps.\n")
    ref = run(["text2wave", str(text), "-o", str(tmp_path / "ref.wav")], festival_env)
    proc = run(["text2wave", str(text), "-o", str(tmp_path / "spoken.wav"),
                "-eval", str(plugin_path()),
                "-eval", f"(festvis.install {scheme_string(str(bad))})"], festival_env)
    stderr = proc.stderr.decode("latin-1")
    assert proc.returncode == 0, stderr
    assert ref.returncode == 0
    assert (tmp_path / "spoken.wav").read_bytes() == (tmp_path / "ref.wav").read_bytes()
    assert stderr.count("cannot create the directory") == 1
    assert stderr.count("could not save utterance") == 2  # once per utterance, each once


def test_reloading_and_reinstalling_adds_one_hook(festival_env, tmp_path):
    out = tmp_path / "o"
    plugin = scheme_string(str(plugin_path()))
    script = tmp_path / "twice.scm"
    script.write_text(
        f"(load {plugin}) (festvis.install {scheme_string(str(out))})\n"
        f"(load {plugin}) (festvis.install {scheme_string(str(out))})\n"
        f"(festvis.install {scheme_string(str(out))})\n"
        "(set! u (utt.synth (Utterance Text \"Bob.\")))\n"
        # A synthesis method may apply after_synth_hooks a second time (MBROLA_Synth does).
        "(apply_hooks after_synth_hooks u)\n"
        "(format t \"hooks=%d\\n\" (length after_synth_hooks))\n"
    )
    proc = run(["festival", "-b", str(script)], festival_env)
    assert proc.returncode == 0, proc.stderr
    assert b"hooks=2" in proc.stdout  # kal's rescale and festvis, once
    assert sorted(p.name for p in out.iterdir()) == ["utt.run", "utt0001.segs",
                                                    "utt0001.utt", "utt0001.wav"]


def test_numbering_continues_and_never_overwrites(festival_env, tmp_path):
    out = tmp_path / "o"
    for _ in range(2):
        proc = run(["festival", "-b", str(plugin_path()),
                    f"(festvis.install {scheme_string(str(out))})",
                    "(utt.synth (Utterance Text \"Bob.\"))"], festival_env)
        assert proc.returncode == 0
    assert sorted(p.name for p in out.glob("*.wav")) == ["utt0001.wav", "utt0002.wav"]


def test_pho_files_are_what_mbrola_would_get(festival_env, tmp_path):
    # festvis_save pho writes Festival's own MBROLA input (save_segments_mbrola);
    # festvis reads it like any .pho, with the same phones and durations as the segs.
    out = tmp_path / "o"
    proc = run(["festival", "-b", str(plugin_path()),
                "(set! festvis_save '(segs pho))",
                f"(festvis.install {scheme_string(str(out))})",
                "(utt.synth (Utterance Text \"Mama paid.\"))"], festival_env)
    assert proc.returncode == 0, proc.stderr
    pho = read(out / "utt0001.pho")
    segs = read(out / "utt0001.segs")
    assert pho.format == "pho"
    assert pho.labels() == segs.labels()
    for a, b in zip(pho.segments, segs.segments, strict=True):
        assert a.end == pytest.approx(b.end, abs=0.005 * len(segs.segments))
    assert any(s.pitch for s in pho.segments)  # the F0 targets came along


def assert_video_matches_wave(video: Path, wav: Path) -> None:
    from festvis.render.probe import probe

    n, rate = frames(wav)
    info = probe(video)
    assert info.n_frames > 0 and info.audio_rate is not None
    assert abs(info.n_frames / info.fps - n / rate) <= 1 / info.fps
    assert abs(info.audio_samples / info.audio_rate - n / rate) <= 1 / info.fps


def test_festival_tts_renders_a_video_per_utterance(festival_env, tmp_path):
    out = tmp_path / "videos"
    rc = Path(festival_env["HOME"]) / ".festivalrc"
    rc.write_text(SILENT_AUDIO + snippet(out, render=True, program=PROGRAM,
                                         render_args=("--size", "96x72")))
    text = tmp_path / "in.txt"
    text.write_text("Bob paid me a map.\n")
    proc = run(["festival", "--tts", str(text)], festival_env)
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in out.iterdir()) == ["utt.run", "utt0001.mp4",
                                                    "utt0001.segs", "utt0001.utt",
                                                    "utt0001.wav"]
    assert_video_matches_wave(out / "utt0001.mp4", out / "utt0001.wav")


def test_text2wave_eval_renders_a_video_and_the_joined_stream_renders_too(festival_env,
                                                                          tmp_path):
    out = tmp_path / "parts"
    text = tmp_path / "in.txt"
    text.write_text("Mama made a map.\n")
    cfg = tmp_path / "festvis setup.scm"
    cfg.write_text(snippet(out, render=True, program=PROGRAM, stream="-",
                           render_args=("--size", "96x72")))
    spoken = tmp_path / "spoken.wav"
    # the joined segments go down a pipe into festvis render, beside text2wave's wave
    pipeline = (f"text2wave {_sh(text)} -o {_sh(spoken)} -eval {_sh(cfg)} | "
                f"{' '.join(map(_sh, PROGRAM))} render - --audio {_sh(spoken)} "
                f"-o {_sh(tmp_path / 'piped.mp4')} --size 96x72")
    proc = subprocess.run(pipeline, shell=True, env=festival_env, capture_output=True,
                          timeout=300, check=False)
    assert proc.returncode == 0, proc.stderr
    assert_video_matches_wave(out / "utt0001.mp4", out / "utt0001.wav")
    assert_video_matches_wave(tmp_path / "piped.mp4", spoken)


def _sh(word: object) -> str:
    import shlex

    return shlex.quote(str(word))


def test_snippet_paths_with_quotes_backslashes_and_spaces(festival_env, tmp_path):
    # The only Scheme festvis writes with a user's string in it is a snippet's file names.
    out = tmp_path / 'a "quoted" \\ dir (1)'
    cfg = tmp_path / "cfg.scm"
    cfg.write_text(snippet(out, program=PROGRAM))
    proc = run(["festival", "-b", str(cfg), '(utt.synth (Utterance Text "Bob."))'],
               festival_env)
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in out.iterdir()) == ["utt.run", "utt0001.segs",
                                                    "utt0001.utt", "utt0001.wav"]


def test_festival_plugin_command_checks_its_options(capsys):
    from festvis.cli import main

    assert main(["festival-plugin", "--save", "segs,video"]) == 2
    assert "unknown file kind(s) video" in capsys.readouterr().err
    assert main(["festival-plugin", "--render", "--save", "segs"]) == 2
    assert "--render needs wave" in capsys.readouterr().err
    assert main(["festival-plugin", "--dir", "d", "--stream", "-"]) == 0
    out = capsys.readouterr().out
    assert '(festvis.stream "-")' in out and "(festvis.install " in out


def test_festival_tts_session_joined_into_one_video_with_from_dir(festival_env, tmp_path):
    out = tmp_path / "session"
    rc = Path(festival_env["HOME"]) / ".festivalrc"
    rc.write_text(SILENT_AUDIO + snippet(out, program=PROGRAM))
    text = tmp_path / "in.txt"
    text.write_text("Bob paid. Mama made a map.\n")
    assert run(["festival", "--tts", str(text)], festival_env).returncode == 0
    video = tmp_path / "all of it.mp4"
    keep = tmp_path / "joined"
    proc = run([*PROGRAM, "festival", "--from-dir", str(out), "-o", str(video),
                "--size", "96x72", "--keep", str(keep)], festival_env)
    assert proc.returncode == 0, proc.stderr
    parts = sorted(out.glob("utt*.wav"))
    assert len(parts) == 2
    assert wave_data(keep / "festival.wav") == b"".join(wave_data(p) for p in parts)
    assert_video_matches_wave(video, keep / "festival.wav")
    assert read(keep / "festival.segs").labels().count("pau") >= 3
    bad = run([*PROGRAM, "festival", "Hi.", "--from-dir", str(out), "-o", str(video)],
              festival_env)
    assert bad.returncode == 2 and b"give no text" in bad.stderr


def test_from_dir_takes_only_the_latest_sessions_utterances(festival_env, tmp_path):
    # Two Festival sessions write into the same folder; --from-dir joins the second's
    # one utterance, not the first's two, and says what it left out.
    out = tmp_path / "session"
    rc = Path(festival_env["HOME"]) / ".festivalrc"
    rc.write_text(SILENT_AUDIO + snippet(out, program=PROGRAM))
    first, second = tmp_path / "one.txt", tmp_path / "two.txt"
    first.write_text("Bob paid. Mama made a map.\n")
    second.write_text("Papa.\n")
    for text in (first, second):
        assert run(["festival", "--tts", str(text)], festival_env).returncode == 0
    assert len(list(out.glob("utt*.wav"))) == 3
    assert (out / "utt.run").read_text().splitlines() == [
        "voice kal_diphone", "phoneset radio", "utt0003"]
    keep = tmp_path / "joined"
    proc = run([*PROGRAM, "festival", "--from-dir", str(out), "-o", str(tmp_path / "v.gif"),
                "--size", "96x72", "--keep", str(keep)], festival_env)
    assert proc.returncode == 0, proc.stderr
    assert wave_data(keep / "festival.wav") == wave_data(out / "utt0003.wav")
    err = proc.stderr.decode()
    assert "the latest Festival run's 1 utterance(s) (utt0003..utt0003); 2 from earlier " \
           "runs left out" in err
    # the voice and phone set are reported, as say reports espeak-ng's voice
    assert "Festival voice 'kal_diphone' (Festival phone set radio, labels read as phone " \
           "set radio): " in err
    # a folder without a run file (hand-made) is joined whole, and says so
    (out / "utt.run").unlink()
    proc = run([*PROGRAM, "festival", "--from-dir", str(out), "-o", str(tmp_path / "w.gif"),
                "--size", "96x72"], festival_env)
    assert proc.returncode == 0, proc.stderr
    assert b"no utt.run" in proc.stderr and b"all 3 numbered utterance(s) joined" in proc.stderr


def test_festival_reports_voice_and_phone_set(festival_env, tmp_path):
    proc = run([*PROGRAM, "festival", "Bob paid.", "-o", str(tmp_path / "v.gif"),
                "--size", "96x72"], festival_env)
    assert proc.returncode == 0, proc.stderr
    assert b"Festival voice 'kal_diphone' (Festival phone set radio, labels read as phone " \
           b"set radio): " in proc.stderr


def test_render_arg_options_reach_festvis_render(festival_env, tmp_path):
    # the snippet printed by `festvis festival-plugin --render --render-arg=...`, as the
    # README shows it, installed in ~/.festivalrc: the video gets those options
    out = tmp_path / "videos"
    printed = subprocess.run([*PROGRAM, "festival-plugin", "--dir", str(out), "--render",
                              "--render-arg=--size", "--render-arg=64x48",
                              "--render-arg=--view", "--render-arg=profile"],
                             capture_output=True, text=True, check=True).stdout
    assert '"--size" "64x48" "--view" "profile"' in printed
    rc = Path(festival_env["HOME"]) / ".festivalrc"
    rc.write_text(SILENT_AUDIO + printed)
    text = tmp_path / "in.txt"
    text.write_text("Bob paid.\n")
    proc = run(["festival", "--tts", str(text)], festival_env)
    assert proc.returncode == 0, proc.stderr
    from festvis.render.probe import probe, read_frames

    info = probe(out / "utt0001.mp4")
    assert (info.width, info.height) == (64, 48)
    assert subprocess.run([*PROGRAM, "-q", "render", str(out / "utt0001.segs"), "-o",
                           str(tmp_path / "front.mp4"), "--size", "64x48"],
                          env=festival_env).returncode == 0
    assert (read_frames(out / "utt0001.mp4")[0] != read_frames(tmp_path / "front.mp4")[0]
            ).mean() > 0.05  # profile, not the default front view


def test_prefix_and_uninstall(festival_env, tmp_path):
    out = tmp_path / "o"
    script = tmp_path / "s.scm"
    script.write_text(
        f"(load {scheme_string(str(plugin_path()))})\n"
        "(set! festvis_prefix \"take\")\n"
        f"(festvis.install {scheme_string(str(out))})\n"
        "(utt.synth (Utterance Text \"Bob.\"))\n"
        "(format t \"before=%l\\n\" (festvis.installed))\n"
        "(festvis.uninstall)\n"
        "(format t \"after=%l\\n\" (festvis.installed))\n"
        "(utt.synth (Utterance Text \"Mama.\"))\n"
    )
    proc = run(["festival", "-b", str(script)], festival_env)
    assert proc.returncode == 0, proc.stderr
    assert b"before=t" in proc.stdout and b"after=nil" in proc.stdout
    # one utterance saved, under the prefix; the one after uninstall is not
    assert sorted(p.name for p in out.iterdir() if p.suffix != ".run") == [
        "take0001.segs", "take0001.utt", "take0001.wav"]
    assert read(out / "take0001.segs").labels()[:3] == ["pau", "b", "aa"]


def test_typographic_quotes_and_dashes_are_read_as_punctuation(tmp_path, monkeypatch):
    require_tool("festival")
    from festvis.tts.festival import run_festival

    home = tmp_path / "home"
    home.mkdir()
    monkeypatch.setenv("HOME", str(home))
    (tmp_path / "plain").mkdir()
    (tmp_path / "fancy").mkdir()
    plain = run_festival('"Bob" said \'no\' - twice...', tmp_path / "plain")
    fancy = run_festival("\u201cBob\u201d said \u2018no\u2019 \u2013 twice\u2026",
                         tmp_path / "fancy")
    words = [w.text.lower() for w in fancy.utterance.words]
    assert words == ["bob", "said", "no", "twice"]
    # the same phones as the ASCII spelling: nothing spelled out or read as a word
    assert fancy.utterance.labels() == plain.utterance.labels()
