"""Headless Chromium driven by Playwright, to check a page as a person sees it.

Used by the viewer's browser test and by ``python -m viewer check PAGE.html``: open a page,
wait for a condition, take screenshots, and collect what went wrong -- uncaught exceptions,
``console.error`` / ``console.assert`` messages, browser log errors (Playwright reports them as
console messages of their level), and any request that leaves the machine (anything but
``file:``, ``data:``, ``blob:`` and ``about:`` URLs), which would mean the page is not
self-contained.

The browser is the system's Chromium (Debian package ``chromium``; override with the
environment variable ``VIEWER_CHROMIUM``), which Playwright (PyPI ``playwright``) launches
through ``executable_path``: Playwright's own browser builds are never installed or
downloaded. Chromium renders WebGL in software (SwiftShader) and uses a temporary profile; it
is ended when the ``Browser`` context closes.
"""
from __future__ import annotations

import os
import shutil
from pathlib import Path

LOCAL_SCHEMES = ("file:", "data:", "blob:", "about:", "chrome-error:", "devtools:")
#: WebGL without a GPU: SwiftShader through ANGLE (Playwright's own flags do the rest: headless,
#: no sandbox, no first-run, no background networking, ...)
_FLAGS = ("--disable-gpu", "--use-angle=swiftshader", "--enable-unsafe-swiftshader")


def find_chromium() -> str | None:
    """Path of a Chromium binary: ``$VIEWER_CHROMIUM``, else ``chromium`` and its usual
    aliases on PATH; None when there is none."""
    env = os.environ.get("VIEWER_CHROMIUM")
    if env:
        return shutil.which(env)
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

    # -- life cycle ----------------------------------------------------------------------
    def __enter__(self) -> "Browser":
        from playwright.sync_api import Error, sync_playwright
        self._playwright = sync_playwright().start()
        try:
            self._browser = self._playwright.chromium.launch(
                executable_path=self.binary, headless=True, args=list(_FLAGS),
                timeout=self.timeout * 1000)
            self._page = self._browser.new_page(
                viewport={"width": self.size[0], "height": self.size[1]}, device_scale_factor=1)
        except Error as exc:
            self.__exit__(None, None, None)
            raise BrowserError(f"{self.binary} could not be started by Playwright: "
                               f"{str(exc).splitlines()[0]}") from None
        except BaseException:
            self.__exit__(None, None, None)
            raise
        self._page.set_default_timeout(self.timeout * 1000)
        self._page.on("pageerror", self._uncaught)
        self._page.on("console", self._console)
        self._page.on("request", self._request)
        return self

    def __exit__(self, *exc) -> None:
        browser = getattr(self, "_browser", None)
        if browser is not None:
            try:
                browser.close()
            except Exception:  # noqa: BLE001 - closing anyway
                pass
        self._playwright.stop()

    # -- what goes wrong -----------------------------------------------------------------
    def _uncaught(self, error) -> None:
        text = error.stack or str(error)
        self.problems.append(f"uncaught exception: {text.splitlines()[0] if text else error}")

    def _console(self, message) -> None:
        if message.type == "error" and not message.args:  # a browser log entry (Log domain)
            self.problems.append(f"log error: {message.text} {message.location.get('url', '')}")
        elif message.type in ("error", "assert"):
            self.problems.append(f"console.{message.type}: {message.text}")

    def _request(self, request) -> None:
        if not request.url.startswith(LOCAL_SCHEMES):
            self.problems.append(f"external request: {request.url}")

    # -- what a test does ----------------------------------------------------------------
    def evaluate(self, expression: str):
        """Value of a JavaScript expression in the page (JSON-able values; a promise is
        awaited)."""
        from playwright.sync_api import Error
        try:
            return self._page.evaluate(expression)
        except Error as exc:
            raise BrowserError(f"{expression!r} threw: {str(exc).splitlines()[0]}") from None

    def wait_for(self, expression: str, what: str) -> None:
        """Poll ``expression`` until it is truthy; BrowserError naming ``what`` on time-out."""
        from playwright.sync_api import TimeoutError
        try:
            self._page.wait_for_function(expression, polling=50, timeout=self.timeout * 1000)
        except TimeoutError:
            raise BrowserError(f"{what}: not true within {self.timeout:g} s ({expression}); "
                               f"problems: {self.problems}") from None

    def open(self, url: str, ready: str = "true") -> None:
        """Load ``url`` afresh (through about:blank: a new #t is a new document) and wait until
        the expression ``ready`` is truthy."""
        self._page.goto("about:blank")
        self._page.goto(url)
        self.wait_for(ready, f"page {url}")

    def next_frame(self) -> None:
        """Return after the page has drawn two more animation frames."""
        self.evaluate("new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")

    def drag(self, start, end, steps: int = 10) -> None:
        """Drag with the left mouse button from ``start`` to ``end`` (viewport px)."""
        mouse = self._page.mouse
        mouse.move(*start)
        mouse.down()
        mouse.move(*end, steps=steps)
        mouse.up()

    def screenshot(self, path: Path | str | None = None) -> bytes:
        """PNG of the viewport (written to ``path`` too if given)."""
        return self._page.screenshot(path=path, type="png")
