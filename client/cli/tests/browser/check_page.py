#!/usr/bin/env python3
"""Loads an HTML page in headless Chromium and reports, as one JSON object
on stdout, what a reader would see: the size of every rendered <svg> (and how many
shapes it draws), the page's width (wider than the window: it scrolls
sideways) and height, every in-page link (its target, and where following
it scrolls the page), every
console error, uncaught exception and browser log error (a resource that
failed to load, for instance), and a screenshot.

Usage: check_page.py CHROMIUM PAGE.html SCREENSHOT.png [WIDTH HEIGHT]

Chromium is driven over the DevTools protocol on a pipe
(``--remote-debugging-pipe``: file descriptors 3 and 4, NUL-terminated JSON
messages), standard library only: no websocket, no port, no package.
Exit status 0 when the page was loaded and measured (whatever it found),
3 when Chromium could not be driven.
"""

from __future__ import annotations

import base64
import fcntl
import json
import os
import subprocess
import sys
import time
from pathlib import Path


class Browser:
    def __init__(self, chromium: str, width: int, height: int) -> None:
        # Chromium reads commands on fd 3 and writes answers on fd 4.
        # The child's ends are moved above 10 first, so that the dup2 to 3
        # and 4 in the child overwrites none of them.
        def high(fd: int) -> int:
            moved = fcntl.fcntl(fd, fcntl.F_DUPFD, 10)
            os.close(fd)
            return moved

        to_child_r, self.to_child = (high(fd) for fd in os.pipe())
        self.from_child, from_child_w = (high(fd) for fd in os.pipe())

        def wire() -> None:
            os.dup2(to_child_r, 3)
            os.dup2(from_child_w, 4)

        args = [
            chromium,
            "--headless=new",
            "--no-sandbox",
            "--disable-gpu",
            "--no-first-run",
            "--no-default-browser-check",
            "--remote-debugging-pipe",
            f"--window-size={width},{height}",
            f"--user-data-dir={os.environ.get('TMPDIR', '/tmp')}/sgp-check-page-{os.getpid()}",
            "about:blank",
        ]
        self.proc = subprocess.Popen(
            args, preexec_fn=wire, pass_fds=(3, 4),
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )
        os.close(to_child_r)
        os.close(from_child_w)
        self.buf = b""
        self.next_id = 0
        self.events: list[dict] = []

    def send(self, method: str, params: dict | None = None, session: str | None = None) -> dict:
        self.next_id += 1
        msg = {"id": self.next_id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(self.to_child, json.dumps(msg).encode() + b"\0")
        while True:
            m = self.read()
            if m.get("id") == self.next_id:
                if "error" in m:
                    raise RuntimeError(f"{method}: {m['error']}")
                return m.get("result", {})
            self.events.append(m)

    def read(self, deadline: float = 60.0) -> dict:
        start = time.monotonic()
        while b"\0" not in self.buf:
            if time.monotonic() - start > deadline:
                raise TimeoutError("no answer from Chromium")
            chunk = os.read(self.from_child, 1 << 16)
            if not chunk:
                raise RuntimeError("Chromium closed the DevTools pipe")
            self.buf += chunk
        raw, self.buf = self.buf.split(b"\0", 1)
        return json.loads(raw)

    def wait_event(self, method: str, session: str, deadline: float = 60.0) -> None:
        if any(e.get("method") == method and e.get("sessionId") == session for e in self.events):
            return
        start = time.monotonic()
        while time.monotonic() - start < deadline:
            m = self.read(deadline)
            self.events.append(m)
            if m.get("method") == method and m.get("sessionId") == session:
                return
        raise TimeoutError(f"no {method}")

    def close(self) -> None:
        try:
            os.write(self.to_child, json.dumps({"id": 0, "method": "Browser.close"}).encode() + b"\0")
        except OSError:
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


# Measures every <svg> (its rendered box, and whether it holds drawn elements).
MEASURE = """JSON.stringify([...document.querySelectorAll('svg')].map(function (s) {
  var r = s.getBoundingClientRect();
  return {width: r.width, height: r.height, shapes: s.querySelectorAll('path,rect,line,polyline,circle,text').length};
}))"""


# Every in-page link (href="#id"): its text, whether its target exists, the
# target's distance from the top of the page (px), and where the page stands
# after following it (window.scrollY, as a reader clicking it would see).
LINKS = """JSON.stringify([...document.querySelectorAll('a[href^="#"]')].map(function (a) {
  var t = document.getElementById(a.getAttribute('href').slice(1));
  var top = t ? t.getBoundingClientRect().top + window.scrollY : null;
  if (t) { a.click(); }
  var scrolled = window.scrollY;
  window.scrollTo(0, 0);
  return {href: a.getAttribute('href'), text: a.textContent, target: !!t, top: top, scrolled: scrolled};
}))"""


def main() -> int:
    if len(sys.argv) not in (4, 6):
        print(__doc__, file=sys.stderr)
        return 2
    chromium, page, shot = sys.argv[1], Path(sys.argv[2]).resolve(), Path(sys.argv[3])
    width, height = (int(sys.argv[4]), int(sys.argv[5])) if len(sys.argv) == 6 else (1366, 900)
    try:
        b = Browser(chromium, width, height)
    except OSError as e:
        print(f"cannot start {chromium}: {e}", file=sys.stderr)
        return 3
    try:
        target = b.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        session = b.send("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
        for domain in ("Page", "Runtime", "Log"):
            b.send(f"{domain}.enable", session=session)
        b.send("Emulation.setDeviceMetricsOverride",
               {"width": width, "height": height, "deviceScaleFactor": 1, "mobile": False}, session=session)
        b.send("Page.navigate", {"url": page.as_uri()}, session=session)
        b.wait_event("Page.loadEventFired", session)
        svgs = json.loads(b.send("Runtime.evaluate", {"expression": MEASURE, "returnByValue": True},
                                 session=session)["result"]["value"])
        page_width = b.send("Runtime.evaluate", {"expression": "document.documentElement.scrollWidth",
                                                 "returnByValue": True}, session=session)["result"]["value"]
        page_height = b.send("Runtime.evaluate", {"expression": "document.documentElement.scrollHeight",
                                                  "returnByValue": True}, session=session)["result"]["value"]
        png = b.send("Page.captureScreenshot", {"format": "png"}, session=session)["data"]
        shot.write_bytes(base64.b64decode(png))
        # Let late log entries arrive.
        b.send("Runtime.evaluate", {"expression": "1"}, session=session)
        errors = []
        for e in b.events:
            method, p = e.get("method"), e.get("params", {})
            if method == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
                errors.append("console." + p["type"] + ": " + " ".join(
                    str(a.get("value", a.get("description", ""))) for a in p.get("args", [])))
            elif method == "Runtime.exceptionThrown":
                d = p.get("exceptionDetails", {})
                errors.append("exception: " + d.get("exception", {}).get("description", d.get("text", "")))
            elif method == "Log.entryAdded" and p.get("entry", {}).get("level") == "error":
                entry = p["entry"]
                errors.append(f"log ({entry.get('source')}): {entry.get('text')} {entry.get('url', '')}".strip())
        links = json.loads(b.send("Runtime.evaluate", {"expression": LINKS, "returnByValue": True},
                                  session=session)["result"]["value"])
        print(json.dumps({"svgs": svgs, "errors": errors, "page_width": page_width, "page_height": page_height,
                          "links": links, "screenshot": str(shot)}))
        return 0
    except (RuntimeError, TimeoutError, KeyError) as e:
        print(f"driving Chromium failed: {e}", file=sys.stderr)
        return 3
    finally:
        b.close()


if __name__ == "__main__":
    sys.exit(main())
