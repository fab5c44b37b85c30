"""Headless chromium driven over the Chrome DevTools Protocol, for tests that open a page.

``Browser`` launches ``chromium --headless=new --remote-debugging-port=0`` with its own profile
folder, reads the port chromium chose from ``DevToolsActivePort`` in that folder, finds the page
target (``/json/list``) and talks to it over a websocket (``websockets.sync.client``). ``open``
loads a URL and returns what a test checks: console errors, uncaught exceptions, log errors
(failed resource loads), every request that left ``file:``/``data:``, the images with their natural
size, and a full-page screenshot as PNG bytes.
"""

from __future__ import annotations

import base64
import contextlib
import json
import shutil
import subprocess
import time
import urllib.request
from dataclasses import dataclass, field
from pathlib import Path

EXECUTABLES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


def find_chromium() -> str | None:
    """The first chromium-like executable on PATH, or None."""
    for name in EXECUTABLES:
        path = shutil.which(name)
        if path:
            return path
    return None


@dataclass
class PageResult:
    """What opening a page gave."""

    console_errors: list[str] = field(default_factory=list)  # console.error/assert, Log errors
    exceptions: list[str] = field(default_factory=list)  # uncaught JS exceptions
    remote_requests: list[str] = field(default_factory=list)  # requests to anything but file: and data:
    images: list[dict] = field(default_factory=list)  # {"src", "complete", "naturalWidth", "naturalHeight"}
    screenshot_png: bytes = b""
    title: str = ""


class Browser:
    """A headless chromium for the length of a ``with`` block (the process is ended on exit)."""

    def __init__(self, executable: str, profile_dir: Path, timeout_s: float = 30.0):
        self.executable, self.profile_dir, self.timeout_s = executable, Path(profile_dir), timeout_s
        self.process: subprocess.Popen | None = None
        self.ws = None
        self._stack = contextlib.ExitStack()
        self._id = 0
        self.events: list[dict] = []

    def __enter__(self) -> Browser:
        try:
            self._start()
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def _start(self) -> None:
        from websockets.sync.client import connect

        self.profile_dir.mkdir(parents=True, exist_ok=True)
        log = open(self.profile_dir / "chromium.log", "wb")
        self.process = subprocess.Popen(
            [self.executable, "--headless=new", "--remote-debugging-port=0", f"--user-data-dir={self.profile_dir}",
             "--no-sandbox", "--disable-gpu", "--no-first-run", "--no-default-browser-check", "--disable-extensions",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             "--hide-scrollbars", "--mute-audio", "about:blank"],
            stdout=log, stderr=subprocess.STDOUT)
        log.close()
        port = self._port()
        deadline = time.monotonic() + self.timeout_s
        target = None
        while target is None:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=5) as response:
                targets = json.loads(response.read())
            target = next((t for t in targets if t.get("type") == "page"), None)
            if target is None:
                if time.monotonic() > deadline:
                    raise RuntimeError("chromium opened no page target")
                time.sleep(0.1)
        # entered as a context manager: websockets >= 17.1 deprecates a bare connect()
        self.ws = self._stack.enter_context(connect(target["webSocketDebuggerUrl"], max_size=None,
                                                    open_timeout=self.timeout_s))

    def _port(self) -> int:
        marker = self.profile_dir / "DevToolsActivePort"
        deadline = time.monotonic() + self.timeout_s
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                log = self.profile_dir / "chromium.log"
                raise RuntimeError(f"chromium exited ({self.process.returncode}); see {log}")
            if marker.is_file():
                lines = marker.read_text().splitlines()
                if lines and lines[0].strip().isdigit():
                    return int(lines[0])
            time.sleep(0.05)
        raise RuntimeError(f"chromium wrote no {marker} within {self.timeout_s} s")

    def __exit__(self, *exc) -> None:
        self._stack.close()
        if self.process is not None and self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(timeout=10)

    def send(self, method: str, params: dict | None = None) -> dict:
        """One DevTools command; events that arrive meanwhile are kept in ``events``."""
        self._id += 1
        self.ws.send(json.dumps({"id": self._id, "method": method, "params": params or {}}))
        deadline = time.monotonic() + self.timeout_s
        while True:
            message = json.loads(self.ws.recv(timeout=max(deadline - time.monotonic(), 0.01)))
            if message.get("id") == self._id:
                if "error" in message:
                    raise RuntimeError(f"{method}: {message['error']}")
                return message.get("result", {})
            self.events.append(message)

    def wait_for(self, event: str) -> dict:
        """Wait for an event (one already received counts)."""
        deadline = time.monotonic() + self.timeout_s
        while True:
            for message in self.events:
                if message.get("method") == event:
                    return message
            message = json.loads(self.ws.recv(timeout=max(deadline - time.monotonic(), 0.01)))
            self.events.append(message)

    def evaluate(self, expression: str):
        """The JSON value of a JavaScript expression in the page."""
        result = self.send("Runtime.evaluate", {"expression": expression, "returnByValue": True,
                                                "awaitPromise": True})
        if "exceptionDetails" in result:
            raise RuntimeError(f"evaluate: {result['exceptionDetails']}")
        return result["result"].get("value")

    def open(self, url: str, width: int = 1280, height: int = 900) -> PageResult:
        """Load ``url``, wait for it and its images, and report (see PageResult)."""
        for domain in ("Page", "Runtime", "Log", "Network"):
            self.send(f"{domain}.enable")
        self.send("Emulation.setDeviceMetricsOverride", {"width": width, "height": height, "deviceScaleFactor": 1,
                                                         "mobile": False})
        self.events.clear()
        self.send("Page.navigate", {"url": url})
        self.wait_for("Page.loadEventFired")
        deadline = time.monotonic() + self.timeout_s
        while not self.evaluate("Array.from(document.images).every(i => i.complete)"):
            if time.monotonic() > deadline:
                break
            time.sleep(0.05)
        out = PageResult()
        out.title = self.evaluate("document.title")
        out.images = self.evaluate("Array.from(document.images).map(i => ({src: i.currentSrc || i.src, "
                                   "complete: i.complete, naturalWidth: i.naturalWidth, "
                                   "naturalHeight: i.naturalHeight}))")
        full = self.evaluate("[document.documentElement.scrollWidth, document.documentElement.scrollHeight]")
        self.send("Emulation.setDeviceMetricsOverride", {"width": width, "height": min(int(full[1]), 16000),
                                                         "deviceScaleFactor": 1, "mobile": False})
        shot = self.send("Page.captureScreenshot", {"format": "png", "captureBeyondViewport": True})
        out.screenshot_png = base64.b64decode(shot["data"])
        self.send("Runtime.evaluate", {"expression": "0"})  # flush events sent before the screenshot
        for message in self.events:
            method, params = message.get("method"), message.get("params", {})
            if method == "Runtime.consoleAPICalled" and params.get("type") in ("error", "assert"):
                out.console_errors.append(" ".join(str(a.get("value", a.get("description", "")))
                                                   for a in params.get("args", [])))
            elif method == "Runtime.exceptionThrown":
                details = params.get("exceptionDetails", {})
                out.exceptions.append(details.get("exception", {}).get("description") or details.get("text", ""))
            elif method == "Log.entryAdded" and params.get("entry", {}).get("level") == "error":
                entry = params["entry"]
                out.console_errors.append(f"{entry.get('text')} ({entry.get('url', '')})")
            elif method == "Network.requestWillBeSent":
                request_url = params.get("request", {}).get("url", "")
                if not request_url.startswith(("file:", "data:")):
                    out.remote_requests.append(request_url)
        return out
