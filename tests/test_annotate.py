"""festvis annotate: the local page, driven in headless Chromium, and the server's safety."""

from __future__ import annotations

import http.client
import json
import os
import subprocess
import sys
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from _chromium import DevTools, launch
from conftest import require_tool
from PIL import Image, ImageDraw

from festvis.annotate import AnnotationServer, check_bind_address, make_saver, page_config
from festvis.errors import UsageError
from festvis.individualize.landmarks import read_landmarks
from festvis.individualize.reference import points_for
from festvis.model import load_model

FRONT_SIZE = (600, 760)
PROFILE_SIZE = (640, 720)


@pytest.fixture(scope="module")
def model():
    return load_model()


@pytest.fixture()
def photos(tmp_path):
    """Two small photos (drawn, not rendered: the page only needs images)."""
    paths = []
    for name, size in (("front.png", FRONT_SIZE), ("profile.jpg", PROFILE_SIZE)):
        im = Image.new("RGB", size, (90, 110, 140))
        d = ImageDraw.Draw(im)
        d.ellipse([size[0] * 0.2, size[1] * 0.1, size[0] * 0.8, size[1] * 0.9],
                  fill=(220, 180, 150))
        p = tmp_path / name
        im.save(p)
        paths.append(p)
    return paths


def _server(model, photos, out, side="right", **kw):
    front, profile = photos
    return AnnotationServer(front, profile, out, page_config(model, side),
                            make_saver(out, front, profile, side), **kw)


def _get(port: int, path: str, host: str | None = None) -> tuple[int, bytes]:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    headers = {"Host": host} if host else {}
    conn.putrequest("GET", path, skip_host=bool(host), skip_accept_encoding=True)
    for k, v in headers.items():
        conn.putheader(k, v)
    conn.endheaders()
    resp = conn.getresponse()
    body = resp.read()
    conn.close()
    return resp.status, body


# ---------------------------------------------------------------------- server safety
def test_serves_its_files_and_the_two_photos(model, photos, tmp_path):
    with _server(model, photos, tmp_path / "lm.json") as srv:
        for path in ("/", "/index.html", "/app.js", "/app.css"):
            status, body = _get(srv.port, path)
            assert status == 200 and body, path
        assert b"festvis annotate" in _get(srv.port, "/")[1]
        assert _get(srv.port, "/photo/front")[1] == photos[0].read_bytes()
        assert _get(srv.port, "/photo/profile")[1] == photos[1].read_bytes()
        cfg = json.loads(_get(srv.port, "/api/config")[1])
        assert cfg["photos"]["front"]["size"] == list(FRONT_SIZE)
        assert [s["name"] for s in cfg["steps"] if s["view"] == "front"] == [
            p.name for p in points_for("front", "right")]
        # the page loads nothing from the network
        for path in ("/", "/app.js", "/app.css"):
            text = _get(srv.port, path)[1].decode()
            assert "http://" not in text and "https://" not in text and "//cdn" not in text


TRAVERSALS = [
    "/../etc/passwd",
    "/../../../../etc/passwd",
    "/%2e%2e/%2e%2e/etc/passwd",
    "/%2E%2E/%2E%2E/etc/passwd",
    "/%2e%2e%2f%2e%2e%2fetc%2fpasswd",
    "/..%2f..%2fetc%2fpasswd",
    "/%252e%252e/etc/passwd",
    "/.%2e/.%2e/etc/passwd",
    "/app.js/../../etc/passwd",
    "/photo/front/../../etc/passwd",
    "/photo/%2e%2e/%2e%2e/etc/passwd",
    "/photo/../index.html",
    "/static/app.js",
    "/etc/passwd",
    "//etc/passwd",
    "/festvis/annotate/server.py",
    "/server.py",
    "/__init__.py",
    "/index.html%00.png",
    "/photo/front.png",
    "/photo/profile.jpg",
    "/..\\..\\etc\\passwd",
]


def test_paths_outside_its_files_get_404(model, photos, tmp_path):
    with _server(model, photos, tmp_path / "lm.json") as srv:
        absolute = [str(photos[0].resolve()), "/" + str(photos[0].resolve()),
                    "/photo/" + str(photos[0].resolve()), str(Path(__file__).resolve()),
                    f"http://127.0.0.1:{srv.port}/../etc/passwd",
                    f"http://127.0.0.1:{srv.port}/%2e%2e/%2e%2e/etc/passwd"]
        for path in TRAVERSALS + absolute:
            status, body = _get(srv.port, path)
            assert status == 404, (path, status)
            assert b"root:" not in body and b"import" not in body


def test_refuses_to_bind_to_anything_but_loopback(model, photos, tmp_path):
    for host in ("0.0.0.0", "", "::", "::1", "192.168.1.10", "10.0.0.1", "example.org"):
        with pytest.raises(UsageError, match=r"127\.0\.0\.1"):
            check_bind_address(host)
        with pytest.raises(UsageError):
            _server(model, photos, tmp_path / "lm.json", host=host)
    assert check_bind_address("localhost") == "127.0.0.1"
    with _server(model, photos, tmp_path / "lm.json", host="127.0.0.1") as srv:
        assert srv.httpd.server_address[0] == "127.0.0.1"
    result = subprocess.run(
        [sys.executable, "-m", "festvis", "annotate", str(photos[0]), str(photos[1]), "-o",
         str(tmp_path / "x.json"), "--host", "0.0.0.0", "--no-browser"],
        capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert "127.0.0.1" in result.stderr and "Traceback" not in result.stderr


def test_an_output_that_is_not_json_is_refused_before_serving(photos, tmp_path, capsys):
    # Regression: -o lm.xyz started the server and would have saved JSON under any name.
    from festvis.cli import main

    assert main(["annotate", str(photos[0]), str(photos[1]), "-o", str(tmp_path / "lm.xyz"),
                 "--no-browser"]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "lm.xyz: the landmarks are written as a .json" in err
    assert not (tmp_path / "lm.xyz").exists()


def test_foreign_host_header_and_missing_token_are_refused(model, photos, tmp_path):
    out = tmp_path / "lm.json"
    with _server(model, photos, out) as srv:
        assert _get(srv.port, "/", host="evil.example:80")[0] == 403
        assert _get(srv.port, "/api/config", host=f"attacker.test:{srv.port}")[0] == 403
        req = urllib.request.Request(srv.url + "api/save", data=b'{"front": {}}', method="POST")
        with pytest.raises(urllib.error.HTTPError) as err:
            urllib.request.urlopen(req, timeout=10)
        assert err.value.code == 403
        bad = urllib.request.Request(
            srv.url + "api/save", method="POST", headers={"X-Festvis-Token": srv.token},
            data=json.dumps({"front": {"nose_root": [5000, 1]}, "profile": {}}).encode())
        with pytest.raises(urllib.error.HTTPError) as err:
            urllib.request.urlopen(bad, timeout=10)
        assert err.value.code == 400
        assert "outside" in json.loads(err.value.read())["error"]
        # a token that is present but wrong is refused before the body is looked at (the
        # same body with the right token was a 400 above): same length, a prefix, empty
        flipped = ("A" if srv.token[0] != "A" else "B") + srv.token[1:]
        for token in (flipped, srv.token[:-1], ""):
            wrong = urllib.request.Request(
                srv.url + "api/save", method="POST", headers={"X-Festvis-Token": token},
                data=json.dumps({"front": {"nose_root": [5000, 1]}, "profile": {}}).encode())
            with pytest.raises(urllib.error.HTTPError) as err:
                urllib.request.urlopen(wrong, timeout=10)
            assert err.value.code == 403, token
            assert json.loads(err.value.read())["error"] == "bad session token"
    assert not out.exists()  # nothing half written


# ---------------------------------------------------------------------- Chromium (CDP)
@pytest.fixture()
def chromium(tmp_path):
    exe = require_tool("chromium", "the annotation page is tested in headless Chromium")
    with launch(exe, tmp_path / "chromium-profile", window=(1280, 900)) as tools:
        yield tools


def _truth(steps) -> dict[str, dict[str, tuple[float, float]]]:
    """Where the simulated user clicks each point: on a jittered grid, well apart, in the photo."""
    rng = np.random.default_rng(3)
    out: dict[str, dict[str, tuple[float, float]]] = {"front": {}, "profile": {}}
    for view, size in (("front", FRONT_SIZE), ("profile", PROFILE_SIZE)):
        names = [st["name"] for st in steps if st["view"] == view]
        cols = 5
        for k, name in enumerate(names):
            gx = (k % cols + 0.5) / cols * size[0]
            gy = (k // cols + 0.5) / (len(names) // cols + 1) * size[1]
            out[view][name] = (float(gx + rng.uniform(-15, 15)), float(gy + rng.uniform(-15, 15)))
    return out


def _click_button(cdp: DevTools, element_id: str) -> None:
    box = cdp.js(f"(() => {{ const r = document.getElementById('{element_id}')"
                 ".getBoundingClientRect(); return {x: r.x + r.width / 2,"
                 " y: r.y + r.height / 2}; })()")
    cdp.click(box["x"], box["y"])


def test_the_page_in_chromium_places_every_point_and_saves(model, photos, tmp_path, chromium):
    out = tmp_path / "landmarks.json"
    cdp = chromium
    with _server(model, photos, out) as srv:
        cdp.call("Page.enable")
        cdp.call("Page.navigate", url=srv.url)
        cdp.wait_for("window.festvisAnnotate && window.festvisAnnotate.ready")
        steps = cdp.js("festvisAnnotate.state.cfg.steps")
        truth = _truth(steps)
        n_front = sum(1 for s in steps if s["view"] == "front")
        for k, _ in enumerate(steps):
            step = cdp.js("festvisAnnotate.step()")
            assert step == steps[k], "the page asks for the points in turn"
            view, name = step["view"], step["name"]
            assert cdp.js("document.getElementById('prompt').textContent").startswith(
                f"Point {k + 1} of {len(steps)}")
            if k == 3:  # zoom in with the wheel around the point's place, then click it
                x, y = truth[view][name]
                c = cdp.js(f"festvisAnnotate.imageToClient('{view}', {x}, {y})")
                s0 = cdp.js(f"festvisAnnotate.state.xf['{view}'].s")
                cdp.mouse("mouseWheel", c["x"], c["y"], deltaX=0, deltaY=-400)
                s1 = cdp.wait_for(f"festvisAnnotate.state.xf['{view}'].s > {s0} && "
                                  f"festvisAnnotate.state.xf['{view}'].s")
                assert s1 > 1.5 * s0
            if k == n_front:
                assert cdp.js("festvisAnnotate.state.view") == "profile"
            x, y = truth[view][name]
            c = cdp.js(f"festvisAnnotate.imageToClient('{view}', {x}, {y})")
            cdp.click(c["x"], c["y"])
            if k == 3:  # back to the whole photo
                _click_button(cdp, "zoom-fit")
                fitted = cdp.js(
                    f"(() => {{ const r = document.getElementById('photo').getBoundingClientRect();"
                    f" const z = festvisAnnotate.state.cfg.photos['{view}'].size;"
                    f" return Math.min(r.width / z[0], r.height / z[1]) * 0.98; }})()")
                assert cdp.js(f"festvisAnnotate.state.xf['{view}'].s") == pytest.approx(fitted)
        placed = cdp.js("festvisAnnotate.state.marks")
        assert sum(len(v) for v in placed.values()) == len(steps)

        # drag the last profile point to a new place (the correction the user makes)
        last = steps[-1]
        x0, y0 = placed[last["view"]][last["name"]]
        new = (x0 - 25.0, y0 + 30.0)
        c0 = cdp.js(f"festvisAnnotate.imageToClient('{last['view']}', {x0}, {y0})")
        c1 = cdp.js(f"festvisAnnotate.imageToClient('{last['view']}', {new[0]}, {new[1]})")
        cdp.drag(c0["x"], c0["y"], c1["x"], c1["y"])
        truth[last["view"]][last["name"]] = new

        _click_button(cdp, "save")
        status = cdp.wait_for("(() => { const t = document.getElementById('status')"
                              ".textContent; return t.startsWith('Saved') && t; })()")
        assert f"Saved {len(steps)} of {len(steps)} points" in status
        assert srv.save_count == 1
        scale = {v: cdp.js(f"festvisAnnotate.state.xf['{v}'].s") for v in ("front", "profile")}

    lm = read_landmarks(out)
    assert lm.side == "right"
    assert lm.front.size == FRONT_SIZE and lm.profile.size == PROFILE_SIZE
    assert lm.front.image == photos[0].name
    for view in ("front", "profile"):
        marked = lm.view(view).points
        assert set(marked) == set(truth[view])
        # a click lands within one screen pixel of the target
        tol = 1.0 / scale[view] + 0.5
        for name, (x, y) in truth[view].items():
            assert abs(marked[name][0] - x) <= tol and abs(marked[name][1] - y) <= tol, name
    on_disk = json.loads(out.read_text())
    assert on_disk["format"] == "festvis-landmarks"
    assert not [p for p in os.listdir(tmp_path) if ".part" in p]  # atomic: no temp left over


def test_an_existing_file_is_loaded_to_be_corrected(model):
    from festvis.individualize.landmarks import landmarks_from_json

    lm = landmarks_from_json({
        "format": "festvis-landmarks", "version": 1,
        "front": {"size": [600, 760], "points": {"nose_root": [300, 200], "old_name": [1, 1]}},
        "profile": {"size": [640, 720], "side": "left", "points": {"nose_tip": [100, 300]}},
        "known_distance": {"view": "front", "from": "nose_root", "to": "old_name", "cm": 3}})
    cfg = page_config(model, "left", lm)
    assert cfg["initial"]["front"] == {"nose_root": [300.0, 200.0]}  # unknown names dropped
    assert cfg["initial"]["profile"] == {"nose_tip": [100.0, 300.0]}
    assert cfg["side"] == "left"
    profile_names = [s["name"] for s in cfg["steps"] if s["view"] == "profile"]
    assert "eye_outer_left" in profile_names and "eye_outer_right" not in profile_names


@pytest.mark.parametrize("width", [900, 1280])
def test_instruction_and_counter_fit_a_narrow_window(model, photos, tmp_path, chromium, width):
    # At 900 px the whole instruction and the "0/32 placed" counter are on screen: not cut,
    # not hidden behind the buttons. FESTVIS_SCREENSHOTS=DIR keeps the pictures to look at.
    import base64

    cdp = chromium
    with _server(model, photos, tmp_path / "lm.json") as srv:
        cdp.call("Emulation.setDeviceMetricsOverride", width=width, height=700,
                 deviceScaleFactor=1, mobile=False)
        cdp.call("Page.enable")
        cdp.call("Page.navigate", url=srv.url)
        cdp.wait_for("window.festvisAnnotate && window.festvisAnnotate.ready")
        n = len(page_config(model, "right")["steps"])
        geometry = cdp.js("""(() => {
            const box = e => { const r = e.getBoundingClientRect();
                               return [r.left, r.top, r.right, r.bottom]; };
            const p = document.getElementById('prompt'), c = document.getElementById('count');
            const buttons = [...document.querySelectorAll('header button')].map(box);
            return {prompt: box(p), count: box(c), text: c.textContent,
                    cut: p.scrollWidth > p.clientWidth + 1 || p.scrollHeight > p.clientHeight + 1,
                    buttons, width: innerWidth};
        })()""")
        shots = os.environ.get("FESTVIS_SCREENSHOTS")
        if shots:
            png = cdp.call("Page.captureScreenshot", format="png")["data"]
            Path(shots, f"annotate-{width}.png").write_bytes(base64.b64decode(png))
    assert geometry["text"] == f"0/{n} placed"
    assert not geometry["cut"]
    for name in ("prompt", "count"):
        left, top, right, bottom = geometry[name]
        assert left >= 0 and right <= width and bottom > top
        for b in geometry["buttons"]:      # nothing overlaps a button
            assert right <= b[0] or left >= b[2] or bottom <= b[1] or top >= b[3]
