# Sphinx configuration of sextant's documentation site. Built by scripts/build-docs.sh,
# which assembles the sources (these docs, generated pages for the command line, the
# scenario keys and the studies) in build/docs/src and builds with warnings as errors.
project = "sextant"
author = "the sextant developers"
release = "0.1.0"
extensions = ["myst_parser", "sphinx.ext.autodoc", "numpydoc", "sphinx.ext.mathjax"]
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence"]
myst_heading_anchors = 3
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
master_doc = "index"
exclude_patterns = ["_build"]
# A wide theme (tables of scenario keys and long code lines fit): Debian's
# python3-pydata-sphinx-theme.
html_theme = "pydata_sphinx_theme"
html_theme_options = {"show_toc_level": 2}
# Typeset maths without a network: Debian's MathJax 2 (libjs-mathjax), copied into
# _static/mathjax by scripts/build-docs.sh; TeX input, CommonHTML output.
html_static_path = ["_static"]
mathjax_path = "mathjax/MathJax.js?config=TeX-AMS_CHTML"
# The docstrings are numpydoc's (Parameters / Returns sections); members are listed by
# autodoc, not by numpydoc's own member tables.
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
autodoc_default_options = {"members": True, "undoc-members": False}
autodoc_typehints = "none"
# Links to the repository's source files (README.md, examples/...) from these pages
# point outside the site: they are not cross-references.
suppress_warnings = ["myst.xref_missing"]
