"""Headless Chromium driven over the Chrome DevTools protocol, to check a page as a person sees it.

Used by the viewer's browser test and by ``python -m viewer check PAGE.html``: open a page,
wait for a condition, take screenshots, and collect what went wrong -- uncaught exceptions,
``console.error`` / ``console.assert`` messages, browser log errors, and any request that
leaves the machine (anything but ``file:``, ``data:``, ``blob:`` and ``about:`` URLs), which
would mean the page is not self-contained.

The browser is the system's Chromium (Debian package ``chromium``; override with the
environment variable ``VIEWER_CHROMIUM``). It renders WebGL in software (SwiftShader), listens
for DevTools on a loopback port of its own choosing, and uses a temporary profile; it is ended
when the ``Browser`` context closes. The protocol client is the ``websockets`` package.
"""
from __future__ import annotations

import base64
import contextlib
import itertools
import json
import os
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

LOCAL_SCHEMES = ("file:", "data:", "blob:", "about:", "chrome-error:", "devtools:")
_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--use-angle=swiftshader",
          "--enable-unsafe-swiftshader", "--no-first-run", "--no-default-browser-check",
          "--disable-extensions", "--disable-background-networking", "--disable-sync",
          "--metrics-recording-only", "--mute-audio", "--hide-scrollbars")


def find_chromium() -> str | None:
    """Path of a Chromium binary: ``$VIEWER_CHROMIUM``, else ``chromium`` and its usual
    aliases on PATH; None when there is none."""
    env = os.environ.get("VIEWER_CHROMIUM")
    if env:
        return env if shutil.which(env) else None
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        path = shutil.which(name)
        if path:
            return path
    return None


class BrowserError(RuntimeError):
    """Chromium could not be started, or did not answer in time."""


class Browser:
    """One headless Chromium with one page.

    Parameters
    ----------
    size : (int, int)
        Viewport width and height (CSS px; screenshots have this size).
    timeout : float
        Seconds to wait for the browser to start and for each ``wait_for``.
    binary : str, optional
        Chromium executable (default ``find_chromium()``).

    Attributes
    ----------
    problems : list of str
        Errors and external requests seen so far, one line each.
    """

    def __init__(self, size=(1200, 800), timeout: float = 60.0, binary: str | None = None):
        self.size, self.timeout = tuple(size), timeout
        self.binary = binary or find_chromium()
        if self.binary is None:
            raise BrowserError("no Chromium binary found (install the Debian package "
                               "`chromium` or set VIEWER_CHROMIUM)")
        self.problems: list[str] = []
        self._ids = itertools.count(1)

    # -- life cycle ----------------------------------------------------------------------
    def __enter__(self) -> "Browser":
        from websockets.sync.client import connect
        self._profile = tempfile.mkdtemp(prefix="viewer-chromium-")
        self._proc = subprocess.Popen(
            [self.binary, *_FLAGS, f"--window-size={self.size[0]},{self.size[1]}",
             "--remote-debugging-address=127.0.0.1", "--remote-debugging-port=0",
             f"--user-data-dir={self._profile}", "about:blank"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            url = self._devtools_url()
            self._stack = contextlib.ExitStack()
            self._ws = self._stack.enter_context(connect(url, max_size=None,
                                                         open_timeout=self.timeout))
            target = self._call("Target.createTarget", url="about:blank")["targetId"]
            self._session = self._call("Target.attachToTarget", targetId=target,
                                       flatten=True)["sessionId"]
            for domain in ("Page", "Runtime", "Log", "Network"):
                self._call(f"{domain}.enable", session=True)
            self._call("Emulation.setDeviceMetricsOverride", session=True,
                       width=self.size[0], height=self.size[1], deviceScaleFactor=1,
                       mobile=False)
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def __exit__(self, *exc) -> None:
        ws = getattr(self, "_ws", None)
        if ws is not None:
            try:
                self._send("Browser.close")
            except Exception:  # noqa: BLE001 - closing anyway
                pass
            self._stack.close()
        try:
            self._proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.wait()
        shutil.rmtree(self._profile, ignore_errors=True)

    def _devtools_url(self) -> str:
        """The browser's DevTools websocket, from the DevToolsActivePort file it writes."""
        port_file = Path(self._profile) / "DevToolsActivePort"
        deadline = time.monotonic() + self.timeout
        while time.monotonic() < deadline:
            if self._proc.poll() is not None:
                raise BrowserError(f"{self.binary} exited with status {self._proc.returncode} "
                                   "before opening DevTools")
            lines = port_file.read_text().split("\n") if port_file.is_file() else []
            if len(lines) >= 2 and lines[0].strip() and lines[1].strip():
                return f"ws://127.0.0.1:{lines[0].strip()}{lines[1].strip()}"
            time.sleep(0.05)
        raise BrowserError(f"{self.binary} did not open DevTools within {self.timeout:g} s")

    # -- protocol ------------------------------------------------------------------------
    def _send(self, method: str, session: bool = False, **params) -> int:
        msg_id = next(self._ids)
        msg = {"id": msg_id, "method": method, "params": params}
        if session:
            msg["sessionId"] = self._session
        self._ws.send(json.dumps(msg))
        return msg_id

    def _call(self, method: str, session: bool = False, **params) -> dict:
        msg_id = self._send(method, session, **params)
        deadline = time.monotonic() + self.timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise BrowserError(f"no answer to {method} within {self.timeout:g} s")
            try:
                msg = json.loads(self._ws.recv(timeout=left))
            except TimeoutError:
                continue
            if msg.get("id") == msg_id:
                if "error" in msg:
                    raise BrowserError(f"{method}: {msg['error'].get('message')}")
                return msg.get("result", {})
            self._event(msg)

    def _event(self, msg: dict) -> None:
        method, p = msg.get("method"), msg.get("params", {})
        if method == "Runtime.exceptionThrown":
            d = p.get("exceptionDetails", {})
            text = d.get("exception", {}).get("description") or d.get("text", "")
            self.problems.append(f"uncaught exception: {text.splitlines()[0] if text else d}")
        elif method == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
            args = " ".join(str(a.get("value", a.get("description", ""))) for a in p["args"])
            self.problems.append(f"console.{p['type']}: {args}")
        elif method == "Log.entryAdded" and p.get("entry", {}).get("level") == "error":
            e = p["entry"]
            self.problems.append(f"log error ({e.get('source')}): {e.get('text')} "
                                 f"{e.get('url', '')}")
        elif method == "Network.requestWillBeSent":
            url = p.get("request", {}).get("url", "")
            if not url.startswith(LOCAL_SCHEMES):
                self.problems.append(f"external request: {url}")

    # -- what a test does ----------------------------------------------------------------
    def evaluate(self, expression: str, await_promise: bool = False):
        """Value of a JavaScript expression in the page (JSON-able values only)."""
        r = self._call("Runtime.evaluate", session=True, expression=expression,
                       returnByValue=True, awaitPromise=await_promise)
        if "exceptionDetails" in r:
            raise BrowserError(f"{expression!r} threw: "
                               f"{r['exceptionDetails'].get('exception', {}).get('description')}")
        return r.get("result", {}).get("value")

    def wait_for(self, expression: str, what: str) -> None:
        """Poll ``expression`` until it is truthy; BrowserError naming ``what`` on time-out."""
        deadline = time.monotonic() + self.timeout
        while not self.evaluate(expression):
            if time.monotonic() > deadline:
                raise BrowserError(f"{what}: not true within {self.timeout:g} s "
                                   f"({expression}); problems: {self.problems}")
            time.sleep(0.05)

    def open(self, url: str, ready: str = "true") -> None:
        """Load ``url`` afresh and wait until the expression ``ready`` is truthy."""
        self._call("Page.navigate", session=True, url="about:blank")
        self._call("Page.navigate", session=True, url=url)
        self.wait_for(ready, f"page {url}")

    def next_frame(self) -> None:
        """Return after the page has drawn two more animation frames."""
        self.evaluate("new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))",
                      await_promise=True)

    def drag(self, start, end, steps: int = 10) -> None:
        """Drag with the left mouse button from ``start`` to ``end`` (viewport px)."""
        (x0, y0), (x1, y1) = start, end
        self._call("Input.dispatchMouseEvent", session=True, type="mousePressed", x=x0, y=y0,
                   button="left", buttons=1, clickCount=1)
        for k in range(1, steps + 1):
            self._call("Input.dispatchMouseEvent", session=True, type="mouseMoved",
                       x=x0 + (x1 - x0) * k / steps, y=y0 + (y1 - y0) * k / steps,
                       button="left", buttons=1)
        self._call("Input.dispatchMouseEvent", session=True, type="mouseReleased", x=x1, y=y1,
                   button="left", buttons=0, clickCount=1)

    def screenshot(self, path: Path | str | None = None) -> bytes:
        """PNG of the viewport (written to ``path`` too if given)."""
        data = base64.b64decode(self._call("Page.captureScreenshot", session=True,
                                           format="png")["data"])
        if path is not None:
            Path(path).write_bytes(data)
        return data
