"""Debian's headless ``chromium``, driven over the DevTools protocol on a pipe (standard library only).

:class:`Browser` opens one page, evaluates JavaScript in it and takes screenshots. The protocol
runs over ``--remote-debugging-pipe``: the browser reads commands on its fd 3 and answers on its
fd 4, each message JSON ended by a NUL byte.
"""

from __future__ import annotations

import base64
import contextlib
import json
import os
import shutil
import subprocess
import time


def chromium() -> str | None:
    """The chromium binary, or ``None`` (``apt-get install chromium``)."""
    return shutil.which("chromium") or shutil.which("chromium-browser")


class Browser:
    """A headless chromium with one page; a context manager that kills the browser on leaving."""

    def __init__(self, width: int = 1280, height: int = 800):
        binary = chromium()
        if binary is None:
            raise RuntimeError("no chromium on this machine")
        to_browser_r, self._to_browser = os.pipe()
        self._from_browser, from_browser_w = os.pipe()
        # the browser's ends move above 10, clear of the 3 and 4 they are put on below
        to_browser_r, from_browser_w = (_high(fd) for fd in (to_browser_r, from_browser_w))
        flags = ["--headless=new", "--no-sandbox", "--disable-gpu", "--use-gl=swiftshader",
                 "--enable-unsafe-swiftshader", "--remote-debugging-pipe", f"--window-size={width},{height}",
                 "--no-first-run", "--user-data-dir=" + _tmpdir(), "about:blank"]
        # bash (which takes fds above 9) puts the pipe's ends on the fds chromium expects, then becomes chromium
        script = f'exec "$0" "$@" 3<&{to_browser_r} 4>&{from_browser_w} {to_browser_r}<&- {from_browser_w}>&-'
        self.process = subprocess.Popen(["bash", "-c", script, binary, *flags], pass_fds=(to_browser_r, from_browser_w),
                                        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        os.close(to_browser_r)
        os.close(from_browser_w)
        self._next_id = 0
        self._buffer = b""
        target = self._call("Target.createTarget", {"url": "about:blank"})["targetId"]
        self._session = self._call("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
        self._call("Page.enable", session=True)

    def _call(self, method: str, params: dict | None = None, session: bool = False, timeout: float = 60.0) -> dict:
        self._next_id += 1
        message = {"id": self._next_id, "method": method, "params": params or {}}
        if session:
            message["sessionId"] = self._session
        os.write(self._to_browser, json.dumps(message).encode() + b"\0")
        deadline = time.monotonic() + timeout
        while True:
            while b"\0" in self._buffer:
                raw, self._buffer = self._buffer.split(b"\0", 1)
                reply = json.loads(raw)
                if reply.get("id") == self._next_id:
                    if "error" in reply:
                        raise RuntimeError(f"{method}: {reply['error']}")
                    return reply.get("result", {})
            if time.monotonic() > deadline:
                raise TimeoutError(f"{method}: no answer in {timeout} s")
            chunk = os.read(self._from_browser, 1 << 16)
            if not chunk:
                raise RuntimeError("chromium closed the pipe")
            self._buffer += chunk

    def open(self, url: str, settle_s: float = 4.0) -> None:
        """Load ``url`` and give its scripts ``settle_s`` to draw."""
        self._call("Page.navigate", {"url": url}, session=True)
        time.sleep(settle_s)

    def evaluate(self, expression: str):
        """The value of a JavaScript expression in the page (JSON-able values only)."""
        result = self._call("Runtime.evaluate", {"expression": expression, "returnByValue": True,
                                                 "awaitPromise": True}, session=True)
        return result.get("result", {}).get("value")

    def screenshot(self, path) -> bytes:
        """The page as PNG, written to ``path``; returns the bytes."""
        data = base64.b64decode(self._call("Page.captureScreenshot", {"format": "png"}, session=True)["data"])
        with open(path, "wb") as fh:
            fh.write(data)
        return data

    def close(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait(timeout=30)
        for fd in (self._to_browser, self._from_browser):
            with contextlib.suppress(OSError):
                os.close(fd)

    def __enter__(self) -> Browser:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _high(fd: int) -> int:
    import fcntl

    high = fcntl.fcntl(fd, fcntl.F_DUPFD, 10)
    os.close(fd)
    return high


def _tmpdir() -> str:
    import tempfile

    return tempfile.mkdtemp(prefix="pbd-chromium-")
