"""A screenshot of the ``festvis annotate`` page (for the README), in headless Chromium.

    python scripts/individualize_annotate_screenshot.py FRONT PROFILE LANDMARKS.json -o PNG

Serves the page for the two photos with the given landmarks loaded (as when a file is
being corrected), opens it in headless Chromium through the DevTools protocol
(``websocket-client``, in the ``test`` extra), steps to the ``--step``-th point and
saves a screenshot.
"""

from __future__ import annotations

import argparse
import base64
import json
import shutil
import subprocess
import tempfile
import time
import urllib.request
from pathlib import Path


def main() -> None:
    import websocket

    from festvis.annotate import AnnotationServer, make_saver, page_config
    from festvis.individualize.landmarks import read_landmarks
    from festvis.model import load_model

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("front")
    parser.add_argument("profile")
    parser.add_argument("landmarks")
    parser.add_argument("-o", "--output", default="docs/individualize_annotate.png")
    parser.add_argument("--step", type=int, default=9, help="which point the page asks for")
    parser.add_argument("--size", default="1100x640")
    args = parser.parse_args()
    w, h = (int(v) for v in args.size.split("x"))
    lm = read_landmarks(args.landmarks)
    with tempfile.TemporaryDirectory() as tmp:
        scratch = Path(tmp) / "landmarks.json"  # the page never writes the real file here
        server = AnnotationServer(Path(args.front), Path(args.profile), scratch,
                                  page_config(load_model(), lm.side, lm),
                                  make_saver(scratch, Path(args.front), Path(args.profile),
                                             lm.side)).start()
        profile = Path(tmp) / "chromium"
        exe = shutil.which("chromium") or shutil.which("chromium-browser")
        proc = subprocess.Popen(
            [exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
             "--no-first-run", "--disable-background-networking", "--disable-component-update",
             "--disable-sync", f"--user-data-dir={profile}", "--remote-debugging-port=0",
             f"--window-size={w},{h}", "--hide-scrollbars", "about:blank"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            port_file = profile / "DevToolsActivePort"
            while not (port_file.exists() and port_file.read_text().strip()):
                time.sleep(0.1)
            port = int(port_file.read_text().split()[0])
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list") as r:
                page = next(t for t in json.load(r) if t["type"] == "page")
            ws = websocket.create_connection(page["webSocketDebuggerUrl"], suppress_origin=True)
            ids = iter(range(1, 10**6))

            def call(method: str, **params):
                i = next(ids)
                ws.send(json.dumps({"id": i, "method": method, "params": params}))
                while True:
                    msg = json.loads(ws.recv())
                    if msg.get("id") == i:
                        return msg.get("result", {})

            def js(expr: str):
                return call("Runtime.evaluate", expression=expr, returnByValue=True,
                            awaitPromise=True)["result"].get("value")

            call("Page.navigate", url=server.url)
            while not js("window.festvisAnnotate && window.festvisAnnotate.ready"):
                time.sleep(0.1)
            for _ in range(args.step):
                js("document.getElementById('next').click()")
            time.sleep(0.5)
            shot = call("Page.captureScreenshot", format="png")
            Path(args.output).parent.mkdir(parents=True, exist_ok=True)
            Path(args.output).write_bytes(base64.b64decode(shot["data"]))
            ws.close()
        finally:
            proc.terminate()
            proc.wait(timeout=10)
            server.shutdown()
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
