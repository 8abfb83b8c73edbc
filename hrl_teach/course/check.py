"""Check a built site in a real browser: Debian's Chromium driven by Playwright.

:func:`check_site` serves ``site`` on ``127.0.0.1`` (a free port, this process only) and visits
every HTML page reachable from ``index.html`` by internal links. On each page it records:

* **console**: every console message of type ``error``, uncaught page errors, and requests
  that failed or answered with an HTTP error (a missing script, stylesheet or font);
* **image**: every ``<img>`` that did not load (``naturalWidth == 0`` once loading is over);
* **link**: every internal link whose target file does not exist, or whose ``#fragment``
  names no element of the target page.

It writes a screenshot of the landing page and of the first page of each part (the first link
under each caption of the sidebar's table of contents). External links are listed, never
followed; the browser runs with networking features off, and nothing but the local server is
contacted.
"""

from __future__ import annotations

import functools
import http.server
import re
import shutil
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import unquote, urldefrag, urlparse

from hrl_teach.errors import UserError

__all__ = ["CHROMIUM", "CHROMIUM_FLAGS", "Problem", "SiteReport", "check_site", "find_chromium"]

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
)
MAX_PAGES = 400
PAGE_TIMEOUT_MS = 30_000
VIEWPORT = {"width": 1280, "height": 900}

# Runs in the page: make lazy images eager, wait until every image has loaded or failed, report them.
_IMAGES_JS = """async () => {
  const imgs = Array.from(document.images);
  imgs.forEach(i => { i.loading = 'eager'; });
  await Promise.all(imgs.map(i => i.complete ? null : new Promise(r => {
    i.addEventListener('load', r); i.addEventListener('error', r); setTimeout(r, 10000); })));
  return imgs.map(i => ({src: i.currentSrc || i.src || i.getAttribute('src') || '', width: i.naturalWidth}));
}"""
# Runs in the page: wait for the web fonts and for MathJax's first typesetting, if the page has MathJax.
_SETTLED_JS = """async () => {
  await document.fonts.ready;
  if (window.MathJax && MathJax.startup && MathJax.startup.promise) await MathJax.startup.promise;
}"""
_LINKS_JS = "() => Array.from(document.querySelectorAll('a[href]')).map(a => a.href)"
_IDS_JS = """() => Array.from(document.querySelectorAll('[id], a[name]')).map(e => e.id || e.getAttribute('name'))"""
# The first page of each part: the first link under each caption of the sidebar's table of contents.
_PARTS_JS = """() => {
  const out = [];
  document.querySelectorAll('nav p.caption, nav .caption').forEach(cap => {
    let next = cap.nextElementSibling;
    while (next && !next.querySelector('a[href]')) next = next.nextElementSibling;
    const link = next ? next.querySelector('a[href]') : null;
    if (link) out.push([cap.textContent.trim(), link.href]);
  });
  return out;
}"""


@dataclass(frozen=True)
class Problem:
    kind: str  # "console", "image" or "link"
    page: str
    detail: str

    def __str__(self) -> str:
        return f"{self.kind}: {self.page}: {self.detail}"


@dataclass
class SiteReport:
    pages: list[str] = field(default_factory=list)
    problems: list[Problem] = field(default_factory=list)
    screenshots: list[Path] = field(default_factory=list)
    images: int = 0
    internal_links: int = 0
    external_links: set[str] = field(default_factory=set)

    @property
    def ok(self) -> bool:
        return not self.problems

    def kinds(self) -> set[str]:
        return {p.kind for p in self.problems}


def find_chromium(executable: str | None = None) -> str:
    """Debian's Chromium (or ``executable``), refusing with the install line when it is not there."""
    path = executable or CHROMIUM
    if not Path(path).exists() and shutil.which(path) is None:
        raise UserError(f"Chromium not found at {path}; apt-get install -y chromium (or pass --chromium PATH)")
    return path


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, format: str, *args: object) -> None:
        pass


@contextmanager
def serve(site: Path) -> Iterator[str]:
    """Serve ``site`` on 127.0.0.1 at a free port for the duration; yields the base URL."""
    handler = functools.partial(_QuietHandler, directory=str(site))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}/"
    finally:
        server.shutdown()
        server.server_close()
        thread.join(timeout=5)


def _target_file(site: Path, base: str, url: str) -> Path | None:
    """The file under ``site`` an internal URL names (``None`` for an external URL)."""
    if not url.startswith(base):
        return None
    path = unquote(urlparse(url).path)[len(urlparse(base).path) :]
    target = site / path
    if path == "" or path.endswith("/"):
        target = target / "index.html"
    return target


def _slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-") or "part"


def check_site(
    site: Path, screenshots: Path | None = None, *, chromium: str | None = None, max_pages: int = MAX_PAGES
) -> SiteReport:
    """Load every page of ``site`` in headless Chromium and report console errors, broken images and links."""
    site = Path(site)
    if not (site / "index.html").is_file():
        raise UserError(f"{site} has no index.html; give the folder `hrl-teach course build` wrote")
    try:
        from playwright.sync_api import Error as PlaywrightError
        from playwright.sync_api import sync_playwright
    except ImportError:
        raise UserError("playwright is not installed; pip install -e '.[docs]' (no `playwright install`)") from None
    executable = find_chromium(chromium)
    report = SiteReport()
    ids: dict[Path, set[str]] = {}
    links: list[tuple[str, str]] = []  # (page, absolute href)
    with serve(site) as base, sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=executable, headless=True, args=list(CHROMIUM_FLAGS))
        try:
            page = browser.new_page(viewport=VIEWPORT)
            current = {"url": ""}

            def note(kind: str, detail: str) -> None:
                report.problems.append(Problem(kind, current["url"], detail))

            page.on("console", lambda m: note("console", m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: note("console", f"uncaught {e}"))
            page.on("requestfailed", lambda r: note("console", f"request failed: {r.url} ({r.failure})"))
            page.on("response", lambda r: note("console", f"HTTP {r.status}: {r.url}") if r.status >= 400 else None)

            queue, seen = [base + "index.html"], set()
            parts: list[tuple[str, str]] = []
            while queue and len(report.pages) < max_pages:
                url = queue.pop(0)
                target = _target_file(site, base, url)
                if url in seen or target is None or target.suffix != ".html" or not target.exists():
                    continue
                seen.add(url)
                current["url"] = url[len(base) :] or "index.html"
                try:
                    page.goto(url, wait_until="load", timeout=PAGE_TIMEOUT_MS)
                    page.evaluate(_SETTLED_JS)
                except PlaywrightError as exc:
                    note("console", f"did not load: {str(exc).splitlines()[0]}")
                    continue
                report.pages.append(current["url"])
                for image in page.evaluate(_IMAGES_JS):
                    report.images += 1
                    if not image["width"]:
                        note("image", f"did not load: {image['src'] or '(no src)'}")
                ids[target.resolve()] = set(page.evaluate(_IDS_JS))
                if not parts:
                    parts = page.evaluate(_PARTS_JS)
                if screenshots is not None and current["url"] == "index.html":
                    report.screenshots.append(_shoot(page, screenshots, "00-landing"))
                for href in page.evaluate(_LINKS_JS):
                    if href.startswith(base):
                        links.append((current["url"], href))
                        queue.append(urldefrag(href)[0])
                    elif href.startswith(("http://", "https://")):
                        report.external_links.add(href)
            if screenshots is not None:
                for n, (caption, href) in enumerate(parts, start=1):
                    current["url"] = href[len(base) :]
                    page.goto(href, wait_until="load", timeout=PAGE_TIMEOUT_MS)
                    page.evaluate(_SETTLED_JS)
                    report.screenshots.append(_shoot(page, screenshots, f"{n:02d}-{_slug(caption)}"))
        finally:
            browser.close()
        for source, href in links:
            report.internal_links += 1
            target = _target_file(site, base, href)
            bare, fragment = urldefrag(href)
            if target is None or not target.exists():
                report.problems.append(Problem("link", source, f"no such file: {href[len(base) :]}"))
            elif fragment and target.suffix == ".html":
                known = ids.get(target.resolve())
                if known is not None and unquote(fragment) not in known:
                    report.problems.append(Problem("link", source, f"no #{fragment} in {bare[len(base) :]}"))
    return report


def _shoot(page, folder: Path, name: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}.png"
    page.wait_for_timeout(200)
    page.screenshot(path=str(path))
    return path
