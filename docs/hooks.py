"""MkDocs hook: the site shows the figures the reports write under examples/results/.

A docs page links a report's figure by its place in the repository (``../../examples/results/X.png``), which
renders on the repository's pages too; the site copies each such figure to ``figures/X.png`` and points the
link there, so the figures keep one home.
"""

from __future__ import annotations

import posixpath
import re
from pathlib import Path

from mkdocs.structure.files import File

RESULTS = Path(__file__).resolve().parents[1] / "examples" / "results"
_LINK = re.compile(r"\]\(([^)\s]+\.png)\)")


def on_files(files, config):
    for png in sorted(RESULTS.rglob("*.png")):
        files.append(File.generated(config, f"figures/{png.relative_to(RESULTS).as_posix()}", abs_src_path=str(png)))
    return files


def on_page_markdown(markdown, page, config, files):
    here = posixpath.dirname(page.file.src_uri)

    def relink(m):
        target = posixpath.normpath(posixpath.join(here, m.group(1)))
        if not target.startswith("../examples/results/"):
            return m.group(0)
        site = "figures/" + target[len("../examples/results/"):]
        return f"]({posixpath.relpath(site, here or '.')})"

    return _LINK.sub(relink, markdown)
