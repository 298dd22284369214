"""Screenshots of five pages of the documentation site, for a reviewer without a browser at hand.

Builds the site (``mkdocs build --strict``), serves it on a local port and has headless Chromium (Debian's
``chromium``, as in CI) draw the home page, MOSEAC, lesson 2, the training API and the paper's results, after
MathJax has typeset them. Writes ``OUT/NAME.png`` (default ``site-screenshots/``).

Run: ``python examples/site_screenshots.py [--out DIR] [--width 1280 --height 1600]``
"""

from __future__ import annotations

import argparse
import functools
import http.server
import os
import shutil
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args) -> None:  # no line per request
        pass
PAGES = {"home": "", "moseac": "algorithms/moseac/", "lesson-2": "notebooks/02_moseac_reward_and_alpha_m/",
         "api-training": "api/training/", "results-paper": "results/paper/"}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("site-screenshots"))
    ap.add_argument("--width", type=int, default=1280)
    ap.add_argument("--height", type=int, default=1600)
    args = ap.parse_args()
    browser = next((b for b in ("chromium", "chromium-browser", "google-chrome") if shutil.which(b)), None)
    if browser is None:
        print("no headless browser: apt-get install chromium", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", tmp], cwd=ROOT, check=True,
                       env={**os.environ, "NO_MKDOCS_2_WARNING": "1"}, capture_output=True)
        handler = functools.partial(_Quiet, directory=tmp)
        server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
        threading.Thread(target=server.serve_forever, daemon=True).start()
        args.out.mkdir(parents=True, exist_ok=True)
        try:
            for name, page in PAGES.items():
                path = args.out.resolve() / f"{name}.png"
                subprocess.run([browser, "--headless=new", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                                f"--window-size={args.width},{args.height}", "--virtual-time-budget=15000",
                                f"--screenshot={path}", f"http://127.0.0.1:{server.server_address[1]}/{page}"],
                               check=True, capture_output=True, timeout=120)
                print(path)
        finally:
            server.shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
