"""The built site in a real browser (headless Chromium, Debian's package, which ``.ci/run`` installs): every page
loads without a JavaScript error, its mathematics is typeset where its source has any, no raw TeX or Sphinx role
is left in its text, and every image it shows is a file of the site."""

from __future__ import annotations

import concurrent.futures as cf
import functools
import http.server
import os
import re
import shutil
import subprocess
import sys
import threading
from html.parser import HTMLParser
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args) -> None:  # no line per request
        pass
BROWSER = next((b for b in ("chromium", "chromium-browser", "google-chrome") if shutil.which(b)), None)
# text that is TeX which MathJax did not typeset, or a docstring role mkdocstrings did not resolve
RAW = re.compile(r"\$\$|\\frac|\\alpha|\\lambda|\\tau\b|\\\(|:(?:func|class|meth|mod|data|attr):")
SKIP = {"code", "pre", "script", "style", "svg", "mjx-container", "textarea", "title"}


class _Text(HTMLParser):
    """The page's visible text outside code, scripts and typeset math; its images' sources; its math count."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.depth, self.text, self.images, self.math = 0, [], [], 0

    def handle_starttag(self, tag, attrs):
        if tag == "mjx-container":
            self.math += 1
        if tag == "img":
            self.images.append(dict(attrs).get("src", ""))
        if tag in SKIP:
            self.depth += 1

    def handle_endtag(self, tag):
        if tag in SKIP and self.depth:
            self.depth -= 1

    def handle_data(self, data):
        if not self.depth:
            self.text.append(data)


def _parse(html: str) -> _Text:
    p = _Text()
    p.feed(html)
    return p


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    out = tmp_path_factory.mktemp("site")
    r = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(out)], cwd=ROOT,
                       capture_output=True, text=True, env={**os.environ, "NO_MKDOCS_2_WARNING": "1"})
    assert r.returncode == 0, r.stderr[-3000:]
    handler = functools.partial(_Quiet, directory=str(out))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    yield out, f"http://127.0.0.1:{server.server_address[1]}"
    server.shutdown()


def _load(url: str) -> tuple[str, str]:
    """The DOM after the page's scripts ran (MathJax included), and the browser's log."""
    r = subprocess.run([BROWSER, "--headless=new", "--no-sandbox", "--disable-gpu", "--enable-logging=stderr",
                        "--v=0", "--virtual-time-budget=15000", "--dump-dom", url],
                       capture_output=True, text=True, timeout=120)
    return r.stdout, r.stderr


@pytest.mark.slow
@pytest.mark.skipif(BROWSER is None, reason="no headless browser (.ci/run installs Debian's chromium)")
def test_every_page_in_a_browser(site):
    out, base = site
    pages = sorted(p.relative_to(out) for p in out.rglob("index.html"))
    assert len(pages) >= len(re.findall(r"\.(?:md|ipynb)\s*$", (ROOT / "mkdocs.yml").read_text(), re.M))
    with cf.ThreadPoolExecutor(max_workers=2) as pool:
        loaded = dict(zip(pages, pool.map(lambda p: _load(f"{base}/{p.parent.as_posix()}/"), pages)))
    problems = []
    for page, (dom, log) in loaded.items():
        before = (out / page).read_text()
        errors = [line for line in log.splitlines() if "CONSOLE" in line and ("Uncaught" in line or "Error" in line)]
        if errors:
            problems.append(f"{page}: JavaScript error {errors[0][-200:]}")
        if not dom.strip():
            problems.append(f"{page}: no DOM")
            continue
        after = _parse(dom)
        raw = RAW.search(" ".join(after.text))
        if raw:
            problems.append(f"{page}: raw markup {raw.group(0)!r} in the rendered text")
        source_math = 'class="arithmatex"' in before or bool(re.search(r"\$[^$\s][^$]*\\[a-zA-Z]", " ".join(
            _parse(before).text)))
        if source_math and after.math == 0:
            problems.append(f"{page}: its source has math and none was typeset")
        for src in after.images:
            if src.startswith(("data:", "http")):
                continue
            target = (out / page).parent / src.split("#")[0].split("?")[0]
            if not target.resolve().is_file():
                problems.append(f"{page}: broken image {src}")
    assert not problems, "\n".join(problems)
    # the pages the math was written for did typeset it
    for page in ("algorithms/moseac/index.html", "notebooks/02_moseac_reward_and_alpha_m/index.html",
                 "triggering/index.html"):
        assert _parse(loaded[Path(page)][0]).math > 0, page
