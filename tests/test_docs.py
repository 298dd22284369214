"""The documentation: every page in the site's navigation exists, every relative link resolves, the site builds."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]


def test_the_navigation_lists_every_page_and_only_existing_ones():
    nav = re.findall(r":\s*([\w/.-]+\.md)\s*$", (ROOT / "mkdocs.yml").read_text(), re.M)
    docs = sorted(str(p.relative_to(ROOT / "docs")) for p in (ROOT / "docs").rglob("*.md"))
    assert sorted(nav) == docs


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_resolve(page):
    text = re.sub(r"```.*?```", "", page.read_text(), flags=re.S)
    links = re.findall(r"\]\(([^)\s]+)\)", text)
    broken = [t for t in links if not re.match(r"https?://|#|mailto:", t)
              and not (page.parent / t.split("#")[0]).exists()]
    assert not broken, f"{page.name}: {broken}"


def test_the_readme_is_a_short_guide():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) < 250
    for heading in ("## The two commands", "## Install", "## Quick start", "## Documentation"):
        assert heading in text


def test_the_site_builds_strictly(tmp_path):
    """``mkdocs build --strict``: a broken link, a page outside the navigation, an API reference that names
    no object, a notebook that does not convert, each fails the build."""
    import os
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site")],
                       cwd=ROOT, capture_output=True, text=True, env={**os.environ, "NO_MKDOCS_2_WARNING": "1"})
    assert r.returncode == 0, r.stderr[-3000:]
    site = tmp_path / "site"
    assert "ElasticTimeStep" in (site / "api/environments/index.html").read_text()
    assert "compare_policies" in (site / "api/analysis/index.html").read_text()
    assert (site / "figures/paper/boxes_racing.png").is_file()  # a report's figure, copied by docs/hooks.py
    assert (site / "notebooks/01_elastic_time_steps/index.html").is_file()
    # the mathematics: arithmatex marks the pages' TeX, and MathJax is served from the site itself (no CDN)
    moseac = (site / "algorithms/moseac/index.html").read_text()
    assert '<div class="arithmatex">' in moseac and r"\alpha_m R_t R_\tau" in moseac
    assert "javascripts/mathjax/tex-svg.js" in moseac and (site / "javascripts/mathjax/tex-svg.js").is_file()
    assert "<title>2. The MOSEAC reward and its multiplier α_m" in \
        (site / "notebooks/02_moseac_reward_and_alpha_m/index.html").read_text()
    # the docstrings' Sphinx roles become links (or code), never raw markup
    import re

    for page in (site / "api").rglob("index.html"):
        assert not re.search(r":(func|class|meth|mod|data|attr):", page.read_text()), page
    assert 'href="#lyap_rl.config.default_algo_config"' in (site / "api/configuration/index.html").read_text()
    # every public name of lyap_rl, lyap_rl.envs and lyap_rl.verify has its entry (an anchor) on an API page
    import importlib

    anchors = set(re.findall(r'id="([A-Za-z0-9_.]+)"', " ".join(p.read_text() for p in (site / "api").rglob("*.html"))))
    missing = []
    for package in ("lyap_rl", "lyap_rl.envs", "lyap_rl.verify"):
        for name in importlib.import_module(package).__all__:
            obj = getattr(importlib.import_module(package), name)
            module = obj.__name__ if isinstance(obj, type(re)) else getattr(obj, "__module__", package)
            module = module.replace("lyap_rl.envs", "envs")  # envs/ is documented as the folder it is
            if not {f"{package}.{name}", f"{module}.{name}", module} & anchors:
                missing.append(f"{package}.{name}")
    assert not missing, f"public names without an API entry: {missing}"
