"""The built book: it exists, was built without a warning, and works in a real browser.

`make test` builds the book first (`make book`, with -W: a warning is a failure).
The browser test serves _build/html on 127.0.0.1 and opens every page of the table
of contents in headless Chromium driven by Playwright: Debian's /usr/bin/chromium
when installed, else Playwright's own managed browser (tests/browser.py; `make
chromium` installs one). With neither, the test fails saying what to install. Every
request to another host is aborted and counted as a failure: the book must work
offline.
"""

from __future__ import annotations

import functools
import http.server
import threading
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urldefrag, urlparse

import pytest
import yaml
from book_support import ON_CI, ROOT, missing, toc_files  # noqa: F401

pytestmark = [pytest.mark.book, pytest.mark.xdist_group("browser")]

HTML = ROOT / "_build" / "html"
BOOK_OK = ROOT / "_build" / ".book-ok"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]


TOC = toc_files()


@pytest.fixture(scope="session")
def built():
    if not (HTML / "index.html").exists():
        missing("no _build/html/index.html: run `make book` first")
    return HTML


# ------------------------------------------------------------------ the build


def test_toc_files_exist():
    for f in TOC:
        assert any((ROOT / f"{f}{s}").exists() for s in (".md", ".ipynb")), f"_toc.yml lists {f}, which is missing"


def test_build_had_no_warning(built):
    assert BOOK_OK.exists(), ("_build/.book-ok is missing: the last `make book` failed "
                              "(with -W a warning is an error); run `make book` and read its output")
    for f in TOC:
        page = built / f"{f}.html"
        assert page.exists(), f"{page} was not built"
        assert page.stat().st_mtime <= BOOK_OK.stat().st_mtime, (
            f"{page} is newer than the last successful build; run `make book`")


@pytest.mark.parametrize("f", TOC)
def test_no_page_shows_a_failed_check(built, f):
    """A stored study that disagrees stops the build (StoredStudy.verified raises); no page may say DIFFERS."""
    text = (built / f"{f}.html").read_text(encoding="utf-8")
    assert "DIFFERS" not in text and "StaleResults" not in text, f"{f}.html shows a failed check"


def test_index_redirects_to_root(built):
    assert f"{TOC[0]}.html" in (built / "index.html").read_text(encoding="utf-8")


# --------------------------------------------------------------- the browser


class _Ids(HTMLParser):
    def __init__(self):
        super().__init__()
        self.ids = set()

    def handle_starttag(self, tag, attrs):
        for k, v in attrs:
            if k == "id" or (k == "name" and tag == "a"):
                self.ids.add(v)


@functools.lru_cache(maxsize=None)
def ids_of(path: Path) -> frozenset:
    parser = _Ids()
    parser.feed(path.read_text(encoding="utf-8"))
    return frozenset(parser.ids)


class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


@pytest.fixture(scope="session")
def server(built):
    handler = functools.partial(_Quiet, directory=str(built))
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{httpd.server_address[1]}"
    httpd.shutdown()
    httpd.server_close()


@pytest.fixture(scope="session")
def browser():
    import browser as which  # tests/browser.py: Debian's chromium, else Playwright's own

    try:
        executable, _ = which.find()
    except RuntimeError as exc:
        pytest.fail(str(exc), pytrace=False)  # never a silent skip
    from playwright import sync_api

    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=executable, args=CHROMIUM_ARGS, headless=True)
        yield b
        b.close()


def _host_is_local(url: str) -> bool:
    parsed = urlparse(url)
    return parsed.scheme not in ("http", "https", "ws", "wss") or parsed.hostname == "127.0.0.1"


_WAIT_FOR_MATH_AND_IMAGES = """async () => {
  if (window.MathJax && MathJax.startup && MathJax.startup.promise) { await MathJax.startup.promise; }
  for (const img of document.images) { img.loading = "eager"; }
  await Promise.all([...document.images].map(img => img.complete ? null :
      new Promise(done => { img.addEventListener("load", done); img.addEventListener("error", done); })));
}"""

_PAGE_FACTS = """() => ({
  math: document.querySelectorAll(".math").length,
  mathTypeset: [...document.querySelectorAll(".math")].filter(e => e.querySelector("mjx-container")).length,
  mjx: document.querySelectorAll("mjx-container").length,
  mathErrors: document.querySelectorAll("mjx-merror, [data-mjx-error], .MathJax_Error").length,
  hasMathJax: typeof window.MathJax === "object" && !!window.MathJax.version,
  brokenImages: [...document.images].filter(i => !(i.complete && i.naturalWidth > 0))
                    .map(i => i.getAttribute("src") || i.id),
  links: [...document.querySelectorAll("a[href]")].map(a => a.href),
})"""


def _watch(page, problems: list[str]) -> None:
    """Abort requests to other hosts; record them, console errors and failed loads.

    (Handlers take exactly one argument: Playwright passes more to a handler that
    accepts more.)
    """
    def route(r):
        if _host_is_local(r.request.url):
            r.continue_()
        else:
            problems.append(f"request to another host (aborted): {r.request.url}")
            r.abort()

    def console(m):
        if m.type == "error":
            problems.append(f"console error: {m.text} ({m.location.get('url', '')})")

    def failed(r):
        if _host_is_local(r.url):
            problems.append(f"failed request: {r.url} ({r.failure})")

    def response(r):
        if r.status >= 400:
            problems.append(f"HTTP {r.status}: {r.url}")

    page.route("**/*", route)
    page.on("console", console)
    page.on("pageerror", lambda e: problems.append(f"page error: {e}"))
    page.on("requestfailed", failed)
    page.on("response", response)


# A page gets PAGE_TIMEOUT per wait and PAGE_TRIES tries. On a 2-core machine the
# browser test runs beside notebook tests, and MathJax on a math-heavy page can then
# need more than Playwright's default 30 s before the network is idle (CI once timed
# out on the first pages this way). A page that never settles is reported as that
# page's problem, not as an error of the whole fixture.
PAGE_TIMEOUT = 120_000  # ms
PAGE_TRIES = 3


def _open(context, url: str) -> tuple[dict, list[str]]:
    """Load url until the network is idle and math and images are done; (facts, problems)."""
    from playwright.sync_api import TimeoutError as PlaywrightTimeout

    for attempt in range(1, PAGE_TRIES + 1):
        problems: list[str] = []
        page = context.new_page()
        page.set_default_timeout(PAGE_TIMEOUT)
        _watch(page, problems)
        try:
            page.goto(url, wait_until="load")
            page.wait_for_load_state("networkidle")
            page.evaluate(_WAIT_FOR_MATH_AND_IMAGES)
            facts = page.evaluate(_PAGE_FACTS)
            facts["url"] = page.url
            return facts, problems
        except PlaywrightTimeout as exc:
            last = f"try {attempt} of {PAGE_TRIES}: {exc}"
        finally:
            page.close()
    return None, [f"{url} did not finish loading in {PAGE_TRIES} tries of {PAGE_TIMEOUT // 1000} s ({last})"]


# Session scope, not module: pytest-xdist may interleave this module's tests with
# other modules' on one worker, and a module fixture would then load every page again.
@pytest.fixture(scope="session")
def pages(server, browser):
    """Open every TOC page once; return {file: facts} with the problems seen."""
    context = browser.new_context()
    results = {}
    for f in ["index"] + TOC:
        facts, problems = _open(context, f"{server}/{f}.html")
        facts = facts or {"url": None, "math": 0, "mathTypeset": 0, "mjx": 0, "mathErrors": 0,
                          "hasMathJax": False, "brokenImages": ["(the page did not load)"], "links": []}
        facts["problems"] = problems
        results[f] = facts
    context.close()
    return results


@pytest.mark.parametrize("f", ["index"] + TOC)
def test_page_loads_cleanly(pages, f):
    assert pages[f]["problems"] == [], f"{f}: " + "\n".join(pages[f]["problems"])


@pytest.mark.parametrize("f", TOC)
def test_images_load(pages, f):
    assert pages[f]["brokenImages"] == [], f"{f}: images that did not load: {pages[f]['brokenImages']}"


@pytest.mark.parametrize("f", TOC)
def test_math_is_typeset(pages, f):
    facts = pages[f]
    if facts["math"]:
        assert facts["hasMathJax"], f"{f}: the page has math but MathJax did not load"
        assert facts["mjx"] > 0, f"{f}: the page has math but MathJax rendered none of it"
        assert facts["mathTypeset"] == facts["math"], (
            f"{f}: {facts['math'] - facts['mathTypeset']} of {facts['math']} math elements not typeset")
    assert facts["mathErrors"] == 0, f"{f}: {facts['mathErrors']} MathJax errors"


def test_some_page_has_math(pages):
    assert any(p["mjx"] for p in pages.values()), "no page has typeset math: is MathJax wired?"


@pytest.mark.parametrize("f", TOC)
def test_internal_links_resolve(pages, server, f):
    broken = []
    for href in sorted(set(pages[f]["links"])):
        if not href.startswith(server + "/"):
            continue  # external links are allowed; only loading from outside is not
        url, fragment = urldefrag(href)
        target = HTML / unquote(urlparse(url).path).lstrip("/")
        if target.is_dir():
            target = target / "index.html"
        if not target.exists():
            broken.append(f"{href}: no file {target.relative_to(HTML)}")
        elif fragment and target.suffix == ".html" and unquote(fragment) not in ids_of(target):
            broken.append(f"{href}: no id {fragment!r} in {target.relative_to(HTML)}")
    assert broken == [], f"{f}: broken links:\n" + "\n".join(broken)


def test_mathjax_is_served_locally(built):
    assert (built / "_static" / "mathjax" / "tex-chtml.js").exists()
    for f in TOC:
        html = (built / f"{f}.html").read_text(encoding="utf-8")
        if 'class="math' in html:
            assert "_static/mathjax/tex-chtml.js" in html, f"{f}.html does not load the local MathJax"
