"""The built manual (``make docs``): every public name is in it, and its pages render in a browser.

Run after ``make docs`` (``make docs-test`` does both in CI); every test here skips, with the
reason, when the built site is absent, and the browser tests when Chromium is
(``apt-get install chromium``; ``CHROMIUM=/path`` picks another binary).

The browser is driven through the DevTools protocol over a pipe (``--remote-debugging-pipe``:
JSON messages on file descriptors 3 and 4, standard library only). Each page is loaded, its
headings and entries are read from the live DOM, and every console error, uncaught exception
and failed load (``Runtime.consoleAPICalled``, ``Runtime.exceptionThrown``,
``Log.entryAdded``) fails the test. A full-page screenshot of each is kept under
``docs/_build/screenshots/`` (a CI artifact).
"""

from __future__ import annotations

import base64
import importlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import zlib
from pathlib import Path
from typing import Any, Dict, List, Optional

import pytest
from helpers import REPO

BUILD = Path(os.environ.get("DIRINV_DOCS_BUILD") or REPO / "docs" / "_build")
HTML = BUILD / "html"
SHOTS = BUILD / "screenshots"
#: ``make docs-test`` sets it: there a missing site or browser is a failure, not a skip.
REQUIRED = os.environ.get("DIRINV_DOCS_REQUIRE") == "1"


def absent(reason: str) -> None:
    """Skip, or fail under ``make docs-test``, for a missing site or browser."""
    if REQUIRED:
        pytest.fail(reason)
    pytest.skip(reason)


@pytest.fixture
def site() -> Path:
    if not (HTML / "index.html").is_file():
        absent(f"no built manual at {HTML}: run make docs")
    return HTML


def _chromium() -> Optional[str]:
    for name in (os.environ.get("CHROMIUM"), "chromium", "chromium-browser", "google-chrome"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


# ----------------------------------------------------------------------------- the reference


def _inventory() -> Dict[str, str]:
    """``objects.inv`` of the built site: dotted name -> role (``py:function``, ...)."""
    raw = (HTML / "objects.inv").read_bytes()
    header_end = 0
    for _ in range(4):  # four text lines, then the zlib-compressed entries
        header_end = raw.index(b"\n", header_end) + 1
    out = {}
    for line in zlib.decompress(raw[header_end:]).decode("utf-8").splitlines():
        name, role = line.split(" ", 2)[:2]
        out[name] = role
    return out


def _api_plan():
    sys.path.insert(0, str(REPO / "docs" / "_ext"))
    try:
        return importlib.import_module("dirinv_api")
    finally:
        sys.path.pop(0)


def test_every_public_module_and_name_is_in_the_reference(site):
    api = _api_plan()
    inv = _inventory()
    modules = api.public_modules()
    assert {"dirinv", "dirinv.torch", "dirinv.dask", "dirinv.cli", "dirinv.io"} <= set(modules)
    missing = []
    for modname in modules:
        if inv.get(modname) != "py:module":
            missing.append(modname)
        try:
            module = importlib.import_module(modname)
        except ImportError as e:  # the site was built elsewhere, with the docs extra
            absent(f'{modname} does not import here ({e}): pip install -e ".[docs]"')
        for name in api.exported(module):
            if inspect_kind(getattr(module, name)) == "module":
                continue
            if f"{modname}.{name}" not in inv:
                missing.append(f"{modname}.{name}")
    assert not missing, f"not in the built reference: {missing}"
    # The three front ends' batch functions, and the drop-ins, by name.
    for name in ("dirinv.canonicalize", "dirinv.torch.canonicalize", "dirinv.dask.canonicalize",
                 "dirinv.torch.isaacgym.calc_heading_quat_inv", "dirinv.Motion"):  # fmt: skip
        assert name in inv, name


def inspect_kind(obj: Any) -> str:
    import inspect

    return "module" if inspect.ismodule(obj) else "other"


def test_the_cli_page_holds_the_parsers_help(site):
    from dirinv.cli import build_parser

    text = (HTML / "cli.html").read_text(encoding="utf-8")
    parser = build_parser()
    for action in parser._actions:  # every top-level option and subcommand is shown
        for opt in action.option_strings:
            assert opt in text, opt
    for flag in ("--skip-existing", "--rep", "--humanact12", "--min-clearance", "--compress"):
        assert flag in text, flag


# ----------------------------------------------------------------------------- the browser


class Browser:
    """Headless Chromium over the DevTools protocol on a pipe (fd 3 in, fd 4 out)."""

    def __init__(self, binary: str) -> None:
        self._profile = tempfile.mkdtemp(prefix="dirinv-chromium-")
        to_child_r, self._to_child = os.pipe()
        self._from_child, from_child_w = os.pipe()

        # The child's fds 3 and 4 must be exactly these pipe ends.
        def arrange() -> None:
            os.dup2(to_child_r, 3)
            os.dup2(from_child_w, 4)

        self._proc = subprocess.Popen(
            [
                binary,
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--no-first-run",
                "--remote-debugging-pipe",
                f"--user-data-dir={self._profile}",
                "--window-size=1280,1000",
                "about:blank",
            ],  # fmt: skip
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            preexec_fn=arrange,
            close_fds=False,
        )
        os.close(to_child_r)
        os.close(from_child_w)
        self._buf = b""
        self._id = 0
        self.events: List[Dict[str, Any]] = []
        target = self.call("Target.createTarget", url="about:blank")["targetId"]
        self._session = self.call("Target.attachToTarget", targetId=target, flatten=True)[
            "sessionId"
        ]
        for domain in ("Page", "Runtime", "Log"):
            self.call(f"{domain}.enable", session=True)

    def _read(self, deadline: float) -> Dict[str, Any]:
        while b"\0" not in self._buf:
            if time.monotonic() > deadline:
                raise TimeoutError("Chromium did not answer")
            chunk = os.read(self._from_child, 1 << 16)
            if not chunk:
                raise RuntimeError("Chromium closed its DevTools pipe")
            self._buf += chunk
        msg, self._buf = self._buf.split(b"\0", 1)
        return json.loads(msg)

    def call(self, method: str, session: bool = False, timeout: float = 30, **params: Any) -> Any:
        self._id += 1
        msg: Dict[str, Any] = {"id": self._id, "method": method, "params": params}
        if session:
            msg["sessionId"] = self._session
        os.write(self._to_child, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + timeout
        while True:
            reply = self._read(deadline)
            if reply.get("id") == self._id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply.get("result", {})
            self.events.append(reply)

    def open(self, url: str, timeout: float = 30) -> List[str]:
        """Load a page; the console errors, exceptions and failed loads it caused."""
        self.events.clear()
        self.call("Page.navigate", session=True, url=url)
        deadline = time.monotonic() + timeout
        while not any(e.get("method") == "Page.loadEventFired" for e in self.events):
            self.events.append(self._read(deadline))
        # Let deferred scripts run, then collect what they logged.
        self.evaluate("new Promise(r => setTimeout(r, 500))", await_promise=True)
        return errors_of(self.events)

    def evaluate(self, expression: str, await_promise: bool = False) -> Any:
        res = self.call(
            "Runtime.evaluate",
            session=True,
            expression=expression,
            returnByValue=True,
            awaitPromise=await_promise,
        )
        if "exceptionDetails" in res:
            raise RuntimeError(res["exceptionDetails"])
        return res["result"].get("value")

    def screenshot(self, path: Path) -> None:
        width, height = self.evaluate(
            "[document.documentElement.scrollWidth, document.documentElement.scrollHeight]"
        )
        self.call(
            "Emulation.setDeviceMetricsOverride",
            session=True,
            width=1280,
            height=min(int(height), 6000),
            deviceScaleFactor=1,
            mobile=False,
        )
        data = self.call("Page.captureScreenshot", session=True, format="png")["data"]
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(base64.b64decode(data))

    def close(self) -> None:
        try:
            self.call("Browser.close", timeout=5)
        except (RuntimeError, TimeoutError, OSError):
            pass
        try:
            self._proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.wait()
        os.close(self._to_child)
        os.close(self._from_child)
        shutil.rmtree(self._profile, ignore_errors=True)


def errors_of(events: List[Dict[str, Any]]) -> List[str]:
    """Console errors, uncaught exceptions and error log entries among DevTools events."""
    out = []
    for e in events:
        method, p = e.get("method"), e.get("params", {})
        if method == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
            out.append("console.error: " + " ".join(str(a.get("value")) for a in p["args"]))
        elif method == "Runtime.exceptionThrown":
            out.append("exception: " + p["exceptionDetails"].get("text", ""))
        elif method == "Log.entryAdded" and p["entry"]["level"] == "error":
            out.append(f"log: {p['entry']['text']} {p['entry'].get('url', '')}")
    return out


@pytest.fixture(scope="module")
def browser():
    binary = _chromium()
    if binary is None:
        absent("no Chromium (apt-get install chromium, or CHROMIUM=/path)")
    b = Browser(binary)
    yield b
    b.close()


def test_the_console_check_sees_errors(browser, tmp_path):
    """The check that the pages pass is able to fail: a page with an error is caught."""
    page = tmp_path / "bad.html"
    page.write_text(
        "<html><body><h1>bad</h1><script>console.error('boom')</script>"
        "<script src='missing.js'></script><script>null.x</script></body></html>"
    )
    errors = browser.open(page.as_uri())
    assert any("boom" in e for e in errors), errors
    assert any(e.startswith("exception") for e in errors), errors
    assert any("missing.js" in e or "ERR_FILE_NOT_FOUND" in e for e in errors), errors


def test_home_page_renders(browser, site):
    errors = browser.open((HTML / "index.html").as_uri())
    assert errors == []
    assert browser.evaluate("document.querySelector('h1').textContent").strip("#¶ ") == "dirinv"
    captions = browser.evaluate(
        "[...document.querySelectorAll('.toctree-wrapper .caption-text')].map(e => e.textContent)"
    )
    assert captions == ["Guides", "Reference", "Development"], captions
    links = browser.evaluate("[...document.querySelectorAll('a')].map(a => a.textContent.trim())")
    for title in ("Getting started", "Choosing a motion direction", "Performance",
                  "API reference"):  # fmt: skip
        assert title in links, title
    # The figure loaded (naturalWidth is 0 for a broken image).
    assert browser.evaluate("document.querySelector('main img').naturalWidth") > 0
    browser.screenshot(SHOTS / "index.png")


@pytest.mark.parametrize(
    "page, heading, names",
    [
        (
            "api/generated/dirinv.html",
            "dirinv",
            ["dirinv.canonicalize", "dirinv.motion_direction", "dirinv.yaw_angle", "dirinv.Motion"],
        ),
        (
            "api/generated/dirinv.torch.html",
            "dirinv.torch",
            ["dirinv.torch.canonicalize", "dirinv.torch.calc_heading_quat_inv"],
        ),
    ],  # fmt: skip
)
def test_api_page_renders(browser, site, page, heading, names):
    errors = browser.open((HTML / page).as_uri())
    assert errors == []
    assert browser.evaluate("document.querySelector('h1').textContent").strip("#¶ ") == heading
    for name in names:
        sig = browser.evaluate(
            f"(e => e && e.textContent)(document.getElementById({json.dumps(name)}))"
        )
        assert sig and name.rsplit(".", 1)[1] in sig, (name, sig)
    # numpydoc's sections rendered (a docstring that failed to parse would show raw text).
    sections = browser.evaluate(
        "[...document.querySelectorAll('dl.field-list dt')].map(e => e.textContent.trim())"
    )
    assert any(s.startswith("Parameters") for s in sections), sections[:5]
    browser.screenshot(SHOTS / (page.replace("/", "_").replace(".html", ".png")))
