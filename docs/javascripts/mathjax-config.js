// MathJax 3 (vendored: docs/javascripts/mathjax/tex-svg.js, Apache-2.0; the site needs no CDN).
// Markdown pages write math through pymdownx.arithmatex (\( \) inline, \[ \] display); the notebooks' own cells
// write $...$ and $$...$$, which mkdocs-jupyter leaves as text: both are typeset. Code and pre blocks are skipped.
window.MathJax = {
  tex: {
    inlineMath: [["\\(", "\\)"], ["$", "$"]],
    displayMath: [["\\[", "\\]"], ["$$", "$$"]],
    processEscapes: true,
    processEnvironments: true,
  },
  options: {
    skipHtmlTags: ["script", "noscript", "style", "textarea", "pre", "code"],
  },
  svg: { fontCache: "global" },
};

// mkdocs-material's instant navigation swaps the page without reloading it: typeset each new page
if (typeof document$ !== "undefined") {
  document$.subscribe(() => {
    if (window.MathJax && MathJax.typesetPromise) {
      // the SVG output keeps no per-page cache to clear (clearCache is the CHTML output's)
      if (MathJax.startup.output && typeof MathJax.startup.output.clearCache === "function") {
        MathJax.startup.output.clearCache();
      }
      MathJax.typesetClear();
      MathJax.texReset();
      MathJax.typesetPromise();
    }
  });
}
