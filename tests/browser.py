"""A headless Chromium driven over the Chrome DevTools Protocol, with the standard library only.

`--remote-debugging-pipe` makes the browser read commands on its fd 3 and write replies and events
on its fd 4, each a JSON message ended by a NUL byte: no websocket, no port. A shell puts the two
pipes there (`exec ... 3<&0 4>&1`: the pipes are its stdin and stdout). Every wait has a deadline,
so a hung browser fails the test (TimeoutError) instead of hanging it; the browser gets its own
temporary profile and is killed on the way out.

    with Browser() as browser:
        page = browser.open(path)          # waits for the load event
        page.evaluate("document.title"), page.screenshot(), page.problems
"""

from __future__ import annotations

import base64
import json
import os
import select
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

TIMEOUT = 30.0  # seconds for any one command or wait: a healthy headless start and load takes ~1 s


def chromium() -> str | None:
    """The browser's path, or None when there is none (the tests using it are then skipped)."""
    return shutil.which("chromium") or shutil.which("chromium-browser")


@dataclass
class Page:
    browser: Browser
    session: str
    problems: list[str] = field(default_factory=list)  # console errors, exceptions, failed loads
    loaded: bool = False

    def send(self, method: str, **params) -> dict:
        return self.browser.send(method, params, self.session)

    def evaluate(self, expression: str):
        """The value of a JavaScript expression in the page (returned by value)."""
        reply = self.send("Runtime.evaluate", expression=expression, returnByValue=True, awaitPromise=True)
        if "exceptionDetails" in reply:
            raise RuntimeError(f"{expression!r} threw: {reply['exceptionDetails']}")
        return reply["result"].get("value")

    def screenshot(self) -> bytes:
        """A PNG of the whole page (beyond the viewport)."""
        return base64.b64decode(self.send("Page.captureScreenshot", format="png", captureBeyondViewport=True)["data"])


class Browser:
    def __init__(self, width: int = 1200, height: int = 900, timeout: float = TIMEOUT) -> None:
        self.width, self.height, self.timeout = width, height, timeout
        self._next = 0
        self._buffer = b""
        self._pages: dict[str, Page] = {}

    def __enter__(self) -> Browser:
        exe = chromium()
        if exe is None:
            raise FileNotFoundError("chromium is not installed")
        self.profile = Path(tempfile.mkdtemp(prefix="chromium-profile-"))
        args = [exe, "--headless", "--remote-debugging-pipe", f"--user-data-dir={self.profile}",
                "--no-first-run", "--no-default-browser-check", "--disable-gpu", "--disable-extensions",
                "--disable-background-networking", "--disable-sync", "--mute-audio", "--hide-scrollbars",
                f"--window-size={self.width},{self.height}"]
        if os.geteuid() == 0:
            args.append("--no-sandbox")  # Chromium refuses to start its sandbox as root
        to_browser, self._to = os.pipe()
        self._from, from_browser = os.pipe()
        self._log = open(self.profile / "stderr.txt", "wb")  # noqa: SIM115 (closed in __exit__)
        try:
            self.process = subprocess.Popen(
                ["sh", "-c", 'exec "$@" 3<&0 4>&1 0</dev/null 1>&2', "sh", *args],
                stdin=to_browser, stdout=from_browser, stderr=self._log, start_new_session=True)
        finally:
            os.close(to_browser)
            os.close(from_browser)
        return self

    def __exit__(self, *exc) -> None:
        try:
            if self.process.poll() is None:
                try:
                    self.send("Browser.close", timeout=5.0)
                except (TimeoutError, OSError, RuntimeError):
                    pass
            try:
                self.process.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                os.killpg(self.process.pid, 9)  # its own session: the renderers and the GPU process too
                self.process.wait(timeout=5.0)
        finally:
            os.close(self._to)
            os.close(self._from)
            self._log.close()
            shutil.rmtree(self.profile, ignore_errors=True)

    def stderr(self) -> str:
        return (self.profile / "stderr.txt").read_text(errors="replace")

    # The protocol: a command is {id, method, params[, sessionId]}; its reply carries the same id.

    def send(self, method: str, params: dict | None = None, session: str | None = None,
             timeout: float | None = None) -> dict:
        self._next += 1
        number = self._next
        message = {"id": number, "method": method, "params": params or {}}
        if session is not None:
            message["sessionId"] = session
        os.write(self._to, json.dumps(message).encode() + b"\0")
        reply = self._wait(lambda m: m.get("id") == number, f"the reply to {method}", timeout)
        if "error" in reply:
            raise RuntimeError(f"{method}: {reply['error']}")
        return reply.get("result", {})

    def _wait(self, wanted, what: str, timeout: float | None = None) -> dict:
        """Read messages until one is wanted, handing the events on the way to their pages."""
        deadline = time.monotonic() + (self.timeout if timeout is None else timeout)
        while True:
            while b"\0" in self._buffer:
                raw, self._buffer = self._buffer.split(b"\0", 1)
                message = json.loads(raw)
                if "method" in message and message.get("sessionId") in self._pages:
                    self._event(self._pages[message["sessionId"]], message["method"], message["params"])
                if wanted(message):
                    return message
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError(f"no {what} from chromium within {self.timeout} s; its stderr:\n{self.stderr()}")
            if select.select([self._from], [], [], left)[0]:
                chunk = os.read(self._from, 1 << 20)
                if not chunk:
                    raise RuntimeError(f"chromium closed its pipe waiting for {what} (exit {self.process.poll()}); "
                                       f"its stderr:\n{self.stderr()}")
                self._buffer += chunk

    @staticmethod
    def _event(page: Page, method: str, params: dict) -> None:
        """What a reader would not want to see: console errors and asserts, uncaught exceptions,
        the browser's own error log (a resource that failed to load), failed requests."""
        if method == "Page.loadEventFired":
            page.loaded = True
        elif method == "Runtime.consoleAPICalled" and params["type"] in ("error", "assert"):
            page.problems.append(f"console.{params['type']}: "
                                 + " ".join(str(a.get("value", a.get("description", ""))) for a in params["args"]))
        elif method == "Runtime.exceptionThrown":
            details = params["exceptionDetails"]
            page.problems.append(f"exception: {details.get('exception', {}).get('description', details['text'])}")
        elif method == "Log.entryAdded" and params["entry"]["level"] == "error":
            entry = params["entry"]
            page.problems.append(f"log ({entry['source']}): {entry['text']} {entry.get('url', '')}".rstrip())
        elif method == "Network.loadingFailed":
            page.problems.append(f"request failed: {params['errorText']} ({params.get('type', '?')})")
        elif method == "Network.responseReceived" and params["response"].get("status", 200) >= 400:
            page.problems.append(f"HTTP {params['response']['status']}: {params['response']['url']}")

    def open(self, path: Path) -> Page:
        """A new tab that loaded the file, with everything it reported while loading."""
        target = self.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        session = self.send("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
        page = self._pages[session] = Page(self, session)
        for domain in ("Page", "Runtime", "Log", "Network"):
            page.send(f"{domain}.enable")
        page.send("Emulation.setDeviceMetricsOverride", width=self.width, height=self.height, deviceScaleFactor=1,
                  mobile=False)
        navigated = page.send("Page.navigate", url=Path(path).resolve().as_uri())
        if "errorText" in navigated:
            raise RuntimeError(f"{path}: {navigated['errorText']}")
        if not page.loaded:  # the event may have come before navigate's reply
            self._wait(lambda m: page.loaded, f"the load event of {path}")
        page.evaluate("new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")  # painted
        return page
