"""``festvis player``: the offline page, driven in headless Chromium from file://.

Checked: no network request at all (every request Chromium reports through the DevTools
Network domain is the page's own file:// URL), it plays (the clock and the drawn frames
advance), it scrubs, and at t = 1.0 s each panel shows the same mouth opening as the MP4
that ``festvis render`` writes, frame 25 (1.0 s at 25 fps).

Mouth-opening measure: the number of dark pixels (relative luminance < 0.25) inside the box
of the model's lip points at that frame, projected with festvis's front camera (the page
uses the same camera), padded by 6 px. The oral cavity and the gap between the lips are the
only dark things there. Page and video must agree within 20 % (plus 15 px), and the measure
of an open frame and of a closed one differ by far more than that.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
import pytest
from _chromium import launch
from conftest import require_tool
from PIL import Image

from festvis.cli import main
from festvis.curves import compute_curves
from festvis.export.player import mouth_opening_px, player_page, view_cameras
from festvis.model import load_model
from festvis.phonesets import canonicalize
from festvis.readers import read

SIZE = (640, 480)
#: /a:/ from 0.45 s to 1.15 s, so t = 1.0 s is an open mouth; /m/ at 1.15-1.27 s closes it;
#: the long pause at the end keeps the page playing while a loaded machine answers slowly
PHO = "_ 300\nm 150\na: 700\nm 120\na 250\n_ 3000\n"
MODELS = ("spline", "cohen-massaro")


@pytest.fixture()
def chromium(tmp_path):
    exe = require_tool("chromium", "the player page is tested in headless Chromium")
    with launch(exe, tmp_path / "chromium-profile", window=(1400, 700),
                flags=("--enable-unsafe-swiftshader", "--use-angle=swiftshader",
                        "--autoplay-policy=no-user-gesture-required",
                        "--force-device-scale-factor=1")) as tools:
        yield tools


def _mouth_box(model, alpha: np.ndarray, pad: int = 6) -> tuple[int, int, int, int]:
    from festvis.render import RenderOptions
    from festvis.render.animate import model_scene

    cam = model_scene(model, RenderOptions(view="front", size=SIZE)).camera
    lips = model.points(alpha)[model.groups["lips"]]
    xy = cam.project(lips, SIZE)
    x0, y0 = np.floor(xy.min(axis=0)).astype(int) - pad
    x1, y1 = np.ceil(xy.max(axis=0)).astype(int) + pad
    return int(x0), int(y0), int(x1), int(y1)


def test_page_plays_offline_and_matches_the_video(tmp_path, chromium):
    from festvis.render.probe import read_frames

    pho = tmp_path / "maam.pho"
    pho.write_text(PHO)
    page = tmp_path / "page.html"
    assert main(["-q", "player", str(pho), "-o", str(page), "--coarticulation", ",".join(MODELS),
                 "--size", f"{SIZE[0]}x{SIZE[1]}"]) == 0
    text = page.read_text()
    assert "http://" not in text.replace("http://www.w3.org/", "")  # namespaces are not requests
    cdp = chromium
    cdp.call("Network.enable")
    cdp.call("Page.enable")
    url = page.resolve().as_uri()
    cdp.call("Page.navigate", url=url)
    cdp.wait_for("window.festvisPlayer && (festvisPlayer.ready || festvisPlayer.error)")
    assert cdp.js("window.festvisPlayer.ready"), cdp.js("window.festvisPlayer.error")
    assert cdp.js("festvisPlayer.models") == list(MODELS)

    # plays: the clock runs and frames are drawn; pause stops it
    drawn = cdp.js("festvisPlayer.state.frames")
    cdp.js("document.getElementById('play').click()")
    time.sleep(0.6)
    t_playing = cdp.js("festvisPlayer.time()")
    assert cdp.js("festvisPlayer.state.playing") and t_playing > 0.2
    assert cdp.js("festvisPlayer.state.frames") > drawn
    cdp.js("festvisPlayer.pause()")
    t_paused = cdp.js("festvisPlayer.time()")
    assert not cdp.js("festvisPlayer.state.playing") and t_paused >= t_playing
    time.sleep(0.3)
    assert cdp.js("festvisPlayer.time()") == t_paused

    # scrub by frame: the slider's frame 25 is t = 1.0 s
    cdp.js("(() => { const s = document.getElementById('frame'); s.value = '25';"
           " s.dispatchEvent(new Event('input')); })()")
    assert abs(cdp.js("festvisPlayer.time()") - 1.0) < 1e-9
    cdp.js("festvisPlayer.draw()")
    rect = cdp.js("(() => { const r = document.getElementById('view').getBoundingClientRect();"
                  " return [r.x, r.y, r.width, r.height]; })()")
    assert rect[2:] == [SIZE[0] * len(MODELS), SIZE[1]]
    shot = cdp.screenshot(int(rect[0]), int(rect[1]), SIZE[0] * len(MODELS), SIZE[1])
    Image.fromarray(shot).save(tmp_path / "page_t1.png")
    if os.environ.get("FESTVIS_KEEP_SCREENSHOT"):
        Image.fromarray(shot).save(os.environ["FESTVIS_KEEP_SCREENSHOT"])

    # the view buttons move the camera: profile and three-quarter look different from front
    for view in ("profile", "three-quarter"):
        cdp.js(f"document.querySelector('[data-view=\"{view}\"]').click()")
        other = cdp.screenshot(int(rect[0]), int(rect[1]), SIZE[0], SIZE[1])
        Image.fromarray(other).save(tmp_path / f"page_{view}.png")
        differs = np.abs(other.astype(int) - shot[:, :SIZE[0]].astype(int)).max(axis=2) > 40
        assert differs.mean() > 0.05, view
    cdp.js("document.querySelector('[data-view=\"front\"]').click()")

    # no request left the page: everything Chromium fetched is the page itself
    requests = [e["params"]["request"]["url"] for e in cdp.events
                if e["method"] == "Network.requestWillBeSent"]
    assert requests and set(requests) == {url}, requests

    # with sound: the embedded WAV decodes (Web Audio) and plays along, still without requests
    import wave

    with wave.open(str(tmp_path / "tone.wav"), "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(16000)
        t = np.arange(int(16000 * 4.52)) / 16000
        w.writeframes((8000 * np.sin(2 * np.pi * 220 * t)).astype("<i2").tobytes())
    loud = tmp_path / "loud.html"
    assert main(["-q", "player", str(pho), "-o", str(loud), "--audio",
                 str(tmp_path / "tone.wav")]) == 0
    cdp.events.clear()
    cdp.call("Page.navigate", url=loud.resolve().as_uri())
    cdp.wait_for("window.festvisPlayer && window.festvisPlayer.ready")
    assert cdp.js("festvisPlayer.hasAudio")
    cdp.js("festvisPlayer.play()")
    time.sleep(0.3)
    assert cdp.js("festvisPlayer.time()") > 0.1
    requests = [e["params"]["request"]["url"] for e in cdp.events
                if e["method"] == "Network.requestWillBeSent"]
    assert set(requests) == {loud.resolve().as_uri()}, requests

    model = load_model()
    utt = canonicalize(read(str(pho)))
    for k, name in enumerate(MODELS):
        curves = compute_curves(utt, model, coarticulation=name, fps=25.0)
        video = tmp_path / f"{name}.mp4"
        assert main(["-q", "render", str(pho), "-o", str(video), "--silent",
                     "--coarticulation", name, "--size", f"{SIZE[0]}x{SIZE[1]}"]) == 0
        frames = read_frames(video)
        frame = frames[25]
        Image.fromarray(frame).save(tmp_path / f"{name}_25.png")
        box = _mouth_box(model, curves.alpha[25])
        panel = shot[:, k * SIZE[0]:(k + 1) * SIZE[0]]
        in_page, in_video = mouth_opening_px(panel, box), mouth_opening_px(frame, box)
        assert in_video > 100, (name, in_video)  # the mouth is open at 1.0 s
        print(f"{name}: mouth opening at 1.0 s: page {in_page} px, video {in_video} px")
        assert abs(in_page - in_video) <= 0.2 * in_video + 15, (name, in_page, in_video)
        # the measure tells open from closed: at the /m/ (frame 30, 1.2 s) it is far smaller
        closed = compute_curves(utt, model, coarticulation=name, fps=25.0).alpha[30]
        assert mouth_opening_px(frames[30], _mouth_box(model, closed)) < 0.3 * in_video


def test_page_embeds_everything(tmp_path):
    model = load_model()
    pho = tmp_path / "a.pho"
    pho.write_text(PHO)
    utt = canonicalize(read(str(pho)))
    curves = [compute_curves(utt, model, coarticulation=m, fps=25.0) for m in MODELS]
    page = player_page(model, curves)
    import re

    assert page.count("<script") == 5
    assert not re.search(r"<(script|img|link|audio|video|iframe)[^>]*\s(src|href)=", page)
    assert "default-src 'none'" in page
    cams = view_cameras(model, SIZE)
    assert set(cams) == {"front", "profile", "three-quarter"}
    # the page's cameras are festvis's own (in metres)
    assert np.allclose(np.array(cams["front"]["eye"]) * 100, _front_eye(model))
    assert main(["player", str(pho), "-o", str(tmp_path / "x.txt")]) == 2
    wav = tmp_path / "x.mp3"
    wav.write_bytes(b"ID3")
    assert main(["player", str(pho), "--audio", str(wav), "-o", str(tmp_path / "p.html")]) == 2
    assert not (tmp_path / "p.html").exists()


def _front_eye(model):
    from festvis.render import RenderOptions
    from festvis.render.animate import model_scene

    return np.array(model_scene(model, RenderOptions(view="front", framing="head",
                                                     size=SIZE)).camera.eye)


def test_page_writes_atomically(tmp_path):
    # a failing run (an unknown model) leaves no page
    pho = tmp_path / "a.pho"
    pho.write_text(PHO)
    assert main(["player", str(pho), "--coarticulation", "spline,nope", "-o",
                 str(tmp_path / "p.html")]) == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.pho"]
    assert Path(tmp_path / "a.pho").exists()
