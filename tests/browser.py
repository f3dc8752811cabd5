"""A headless Chromium driven over its DevTools protocol, for the web viewer's test.

Only what the test needs: open a page, record the bytes each URL delivers and the console's
messages, take a screenshot. Chromium comes from the system packages (``apt-get install
chromium``; ``.ci/run`` installs it); :func:`find_chromium` says where it is, or None.
"""

from __future__ import annotations

import base64
import json
import shutil
import socket
import subprocess
import tempfile
import time
import urllib.request
from pathlib import Path

from websockets.sync.client import connect

#: Flags that make Chromium render WebGL in software, as root, with no display.
FLAGS = ("--headless", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
         "--window-size=1600,900", "--disable-gpu-sandbox", "--no-first-run")


def find_chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        found = shutil.which(name)
        if found:
            return found
    return None


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Browser:
    """One Chromium with one page; ``close()`` ends it and removes its profile."""

    def __init__(self, executable: str, start_timeout: float = 30.0) -> None:
        self.profile = tempfile.mkdtemp(prefix="scaractl-chromium-")
        port = free_port()
        self.process = subprocess.Popen(
            [executable, *FLAGS, f"--remote-debugging-port={port}",
             f"--user-data-dir={self.profile}", "about:blank"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            start_new_session=True)
        deadline = time.monotonic() + start_timeout
        while True:
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=2) as r:
                    pages = [t for t in json.load(r) if t["type"] == "page"]
                if pages:
                    break
            except OSError:
                pass
            if time.monotonic() > deadline or self.process.poll() is not None:
                self.close()
                raise RuntimeError("Chromium did not open its DevTools port")
            time.sleep(0.2)
        self._connection = connect(pages[0]["webSocketDebuggerUrl"], max_size=None)
        self.ws = self._connection.__enter__()
        self._id = 0
        self.urls: dict[str, str] = {}          # request id -> URL
        self.received: dict[str, int] = {}      # URL -> bytes delivered to the page
        self.messages: list[str] = []           # console and log texts
        self._replies: dict[int, dict] = {}
        for domain in ("Network", "Log", "Runtime", "Page"):
            self.call(f"{domain}.enable")
        self.call("Emulation.setDeviceMetricsOverride", width=1600, height=900,
                  deviceScaleFactor=1, mobile=False)

    def send(self, method: str, **params) -> int:
        self._id += 1
        self.ws.send(json.dumps({"id": self._id, "method": method, "params": params}))
        return self._id

    def call(self, method: str, timeout: float = 30.0, **params) -> dict:
        """Send a command and return its result (events seen meanwhile are recorded)."""
        ident = self.send(method, **params)
        deadline = time.monotonic() + timeout
        while ident not in self._replies:
            if not self.pump(max(0.0, deadline - time.monotonic())):
                raise TimeoutError(f"no reply to {method}")
        reply = self._replies.pop(ident)
        if "error" in reply:
            raise RuntimeError(f"{method}: {reply['error']}")
        return reply.get("result", {})

    def pump(self, timeout: float) -> bool:
        """Handle one message; False if none came within ``timeout`` [s]."""
        try:
            message = json.loads(self.ws.recv(timeout=timeout))
        except TimeoutError:
            return False
        if "id" in message:
            self._replies[message["id"]] = message
            return True
        params = message.get("params", {})
        method = message.get("method")
        if method == "Network.requestWillBeSent":
            self.urls[params["requestId"]] = params["request"]["url"]
        elif method == "Network.dataReceived":
            url = self.urls.get(params["requestId"], "")
            self.received[url] = self.received.get(url, 0) + params["dataLength"]
        elif method == "Log.entryAdded":
            self.messages.append(params["entry"].get("text", ""))
        elif method == "Runtime.consoleAPICalled":
            self.messages.append(" ".join(str(a.get("value", a.get("description", "")))
                                          for a in params.get("args", [])))
        elif method == "Runtime.exceptionThrown":
            self.messages.append(params["exceptionDetails"].get("text", ""))
        return True

    def wait_until(self, condition, timeout: float) -> bool:
        """Handle events until ``condition()`` holds (True) or ``timeout`` [s] passes (False)."""
        deadline = time.monotonic() + timeout
        while not condition():
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            self.pump(min(left, 1.0))
        return True

    def screenshot(self, path: Path) -> Path:
        data = self.call("Page.captureScreenshot", format="png")["data"]
        path.write_bytes(base64.b64decode(data))
        return path

    def close(self) -> None:
        try:
            if hasattr(self, "ws"):
                self._connection.__exit__(None, None, None)
        finally:
            if self.process.poll() is None:
                self.process.kill()
                self.process.wait()
            shutil.rmtree(self.profile, ignore_errors=True)
