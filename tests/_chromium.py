"""Headless Chromium driven through the DevTools protocol, for the page tests.

One client and one launcher serve ``test_player.py`` (the offline player page) and
``test_annotate.py`` (the annotation page): they differ only in their window size and
a few flags, which the caller passes.
"""

from __future__ import annotations

import base64
import io
import json
import subprocess
import time
import urllib.request
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

#: Flags every test run needs: headless, no GPU, no network of Chromium's own.
BASE_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
              "--no-first-run", "--disable-background-networking",
              "--disable-component-update", "--disable-sync", "--disable-dev-shm-usage")


class DevTools:
    """A minimal Chrome DevTools Protocol client over one page's websocket.

    Events that arrive while it waits for a reply are kept in :attr:`events`
    (the player test reads the Network domain's requests from them).
    """

    def __init__(self, ws_url: str, timeout: float = 60.0) -> None:
        import websocket

        self.ws = websocket.create_connection(ws_url, timeout=timeout, suppress_origin=True)
        self.next_id = 0
        self.events: list[dict] = []

    def call(self, method: str, **params):
        self.next_id += 1
        self.ws.send(json.dumps({"id": self.next_id, "method": method, "params": params}))
        while True:
            msg = json.loads(self.ws.recv())
            if msg.get("id") == self.next_id:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg.get("result", {})
            if "method" in msg:
                self.events.append(msg)

    def js(self, expression: str):
        res = self.call("Runtime.evaluate", expression=expression, returnByValue=True,
                        awaitPromise=True)
        if "exceptionDetails" in res:
            raise RuntimeError(f"{expression}: {res['exceptionDetails']}")
        return res["result"].get("value")

    def wait_for(self, expression: str, timeout: float = 60.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            value = self.js(expression)
            if value:
                return value
            time.sleep(0.1)
        raise TimeoutError(expression)

    def screenshot(self, x: int, y: int, w: int, h: int) -> np.ndarray:
        res = self.call("Page.captureScreenshot", format="png",
                        clip={"x": x, "y": y, "width": w, "height": h, "scale": 1})
        return np.asarray(Image.open(io.BytesIO(base64.b64decode(res["data"]))).convert("RGB"))

    def mouse(self, kind: str, x: float, y: float, **extra) -> None:
        self.call("Input.dispatchMouseEvent", type=kind, x=x, y=y, **extra)

    def click(self, x: float, y: float) -> None:
        self.mouse("mouseMoved", x, y)
        self.mouse("mousePressed", x, y, button="left", buttons=1, clickCount=1)
        self.mouse("mouseReleased", x, y, button="left", buttons=0, clickCount=1)

    def drag(self, x0: float, y0: float, x1: float, y1: float, steps: int = 6) -> None:
        self.mouse("mouseMoved", x0, y0)
        self.mouse("mousePressed", x0, y0, button="left", buttons=1, clickCount=1)
        for k in range(1, steps + 1):
            t = k / steps
            self.mouse("mouseMoved", x0 + t * (x1 - x0), y0 + t * (y1 - y0), button="left",
                       buttons=1)
        self.mouse("mouseReleased", x1, y1, button="left", buttons=0, clickCount=1)

    def close(self) -> None:
        self.ws.close()


@contextmanager
def launch(exe: str, profile: Path, *, window: tuple[int, int],
           flags: Sequence[str] = ()) -> Iterator[DevTools]:
    """Start Chromium on about:blank and yield a client of its first page.

    The DevTools port is read from the profile's ``DevToolsActivePort`` file (port 0
    lets Chromium choose a free one); the browser is terminated on the way out.
    """
    profile.mkdir(parents=True, exist_ok=True)
    proc = subprocess.Popen(
        [exe, *BASE_FLAGS, *flags, f"--user-data-dir={profile}",
         "--remote-debugging-port=0", "--remote-debugging-address=127.0.0.1",
         f"--window-size={window[0]},{window[1]}", "about:blank"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        port_file = profile / "DevToolsActivePort"
        end = time.monotonic() + 60
        while not (port_file.exists() and port_file.read_text().strip()):
            if proc.poll() is not None or time.monotonic() > end:
                pytest.fail("chromium did not start its DevTools endpoint")
            time.sleep(0.1)
        port = int(port_file.read_text().split()[0])
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=10) as r:
            pages = [t for t in json.load(r) if t["type"] == "page"]
        tools = DevTools(pages[0]["webSocketDebuggerUrl"])
        try:
            yield tools
        finally:
            tools.close()
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
