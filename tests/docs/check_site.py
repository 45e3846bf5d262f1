#!/usr/bin/env python3
"""Checks the built documentation site (scripts/build-docs.sh runs it after Sphinx):

- the wide theme (pydata-sphinx-theme, Debian's python3-pydata-sphinx-theme);
- typeset maths offline: MathJax (Debian's libjs-mathjax) inside the site, the pages
  loading it from there, the files its configuration loads present, no script or style
  from outside the site on any page, and theory.html's equations as MathJax's input;
- the Python reference in numpydoc's layout (an Attributes list for each result class
  and a Parameters list for each documented
  function of the package, no field that numpydoc or napoleon invented);
- the studies in the order of the README's table.

  check_site.py HTML_DIR README.md
"""
import glob
import os
import re
import sys

html, readme = sys.argv[1], sys.argv[2]
failures = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        failures.append(what)


def page(name):
    with open(os.path.join(html, name), encoding="utf-8") as f:
        return f.read()


index = page("index.html")
check("pydata-sphinx-theme" in index or "bd-sidebar" in index, "index.html uses the pydata theme")

mj = os.path.join(html, "_static", "mathjax")
# What the TeX-AMS_CHTML configuration loads at run time (every [MathJax]/... path it
# names), the CommonHTML output's font data and the TeX fonts (woff).
config = os.path.join(mj, "config", "TeX-AMS_CHTML.js")
check(os.path.isfile(os.path.join(mj, "MathJax.js")) and os.path.isfile(config), "_static/mathjax: MathJax.js and its configuration")
wanted = sorted(set(re.findall(r"\[MathJax\]/([A-Za-z0-9_/.-]+\.js)", open(config).read()))) if os.path.isfile(config) else []
missing = [w for w in wanted if not os.path.isfile(os.path.join(mj, w))]
check(len(wanted) > 10 and not missing, f"the {len(wanted)} files the configuration loads are in the site" + (f" (missing {missing})" if missing else ""))
for rel in ["jax/output/CommonHTML/fonts/TeX/fontdata.js", "fonts/HTML-CSS/TeX/woff/MathJax_Main-Regular.woff"]:
    check(os.path.isfile(os.path.join(mj, rel)), f"_static/mathjax/{rel} in the site")

theory = page("theory.html")
check(re.search(r'<script[^>]+src="_static/mathjax/MathJax\.js\?config=TeX-AMS_CHTML"', theory) is not None,
      "theory.html loads the site's own MathJax")
maths = re.findall(r'class="math notranslate nohighlight"', theory)
check(len(maths) >= 20, f"theory.html: {len(maths)} equations for MathJax (at least 20)")
check("\\begin{aligned}" in theory and "\\boldsymbol{\\Omega}" in theory, "theory.html: the T-BMT and orbit equations in TeX")
# A $$ block that touches a paragraph is read as inline maths between two stray dollars.
check(not re.search(r'\$<span class="math', theory), "theory.html: no display equation read as inline maths ($$ inside a paragraph)")
displays = re.findall(r'<div class="math notranslate nohighlight">', theory)
check(len(displays) >= 5, f"theory.html: {len(displays)} display equations (at least 5)")

outside = []
for p in glob.glob(os.path.join(html, "**", "*.html"), recursive=True):
    text = open(p, encoding="utf-8").read()
    for m in re.finditer(r'<(?:script|link)[^>]+(?:src|href)="(https?:)?//[^"]+"', text):
        if "<link" in m.group(0) and 'rel="stylesheet"' not in m.group(0) and "preload" not in m.group(0):
            continue  # a hyperlink-like <link>, not a resource
        outside.append(f"{os.path.relpath(p, html)}: {m.group(0)[:100]}")
check(not outside, "no page loads a script or a style from outside the site" + ("".join("\n     " + o for o in outside[:5])))

python = page("python.html")
for fn in ["sextant.run", "sextant.scan", "sextant.optimize", "sextant.scenario", "sextant.optics"]:
    m = re.search(r'<dt class="sig sig-object py" id="' + re.escape(fn) + r'">(.*?)</dd>', python, re.S)
    check(m is not None and ">Parameters" in m.group(1), f"python.html: {fn} has a Parameters list")
for cls in ["sextant.Run", "sextant.Scan", "sextant.Twiss", "sextant.TrackResult"]:
    m = re.search(r'<dt class="sig sig-object py" id="' + re.escape(cls) + r'">(.*?)</dd>', python, re.S)
    check(m is not None and ">Attributes" in m.group(1), f"python.html: {cls} has an Attributes list")
garbled = re.findall(r">\s*Type\s*<", python)
check(not garbled, f"python.html: no invented 'Type' fields ({len(garbled)})")

# The studies: in the README table's order.
order = []
for m in re.finditer(r"\]\(examples/([a-z0-9-]+)\)", open(readme, encoding="utf-8").read()):
    if m.group(1) not in order:
        order.append(m.group(1))
studies = page(os.path.join("studies", "index.html"))
listed = re.findall(r'href="([a-z0-9-]+)/README\.html"', studies)
seen = []
for n in listed:
    if n not in seen:
        seen.append(n)
check(seen[:len(order)] == [n for n in order if n in seen], "studies/index.html lists the studies in the README's order")
check(set(order) <= set(seen), "every study of the README's table is in the site")

print(f"{len(failures)} failed")
sys.exit(1 if failures else 0)
