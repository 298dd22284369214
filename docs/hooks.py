"""MkDocs hooks: the site shows the figures the reports write under examples/results/, and the API pages read
the docstrings' cross-references as links.

A docs page links a report's figure by its place in the repository (``../../examples/results/X.png``), which
renders on the repository's pages too; the site copies each such figure to ``figures/X.png`` and points the
link there, so the figures keep one home.

The docstrings cross-reference with Sphinx roles (``:func:`~lyap_rl.config.default_algo_config```), which
mkdocstrings renders as the role's name before the code. Each role becomes an mkdocs-autorefs reference: a link
to the object's entry where the site documents it, else the name as code (``~`` keeps the last part only).
"""

from __future__ import annotations

import posixpath
import re
from pathlib import Path

from mkdocs.structure.files import File

RESULTS = Path(__file__).resolve().parents[1] / "examples" / "results"
_LINK = re.compile(r"\]\(([^)\s]+\.png)\)")
_ROLE = re.compile(r":(?:func|class|meth|mod|data|attr|exc|obj):<code>(~?)([\w.]+)</code>")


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


def on_page_content(html, page, config, files):
    def link(m):
        short, target = m.group(1) == "~", m.group(2)
        title = target.rsplit(".", 1)[-1] if short else target
        if "." not in target:  # a bare name: no identifier to resolve
            return f"<code>{title}</code>"
        return f'<autoref identifier="{target}" optional><code>{title}</code></autoref>'

    return _ROLE.sub(link, html)


_TEX = re.compile(r"\$([^$]+)\$")
_TEX_NAMES = {r"\alpha": "α", r"\lambda": "λ", r"\tau": "τ", r"\gamma": "γ", r"\psi": "ψ", r"\varepsilon": "ε"}


def _plain(title: str) -> str:
    """A title's inline TeX as plain text (the browser's tab shows no math): ``$\\alpha_m$`` -> ``α_m``."""
    def plain(m):
        text = m.group(1)
        for tex, char in _TEX_NAMES.items():
            text = text.replace(tex, char)
        return text.replace("\\", "").replace("{", "").replace("}", "")

    return _TEX.sub(plain, title)


def on_page_context(context, page, config, nav):
    if page.title and "$" in page.title:
        page.title = _plain(page.title)
    return context
