# Sphinx configuration of sextant's documentation site. Built by scripts/build-docs.sh,
# which assembles the sources (these docs, generated pages for the command line, the
# scenario keys and the studies) in build/docs/src and builds with warnings as errors.
project = "sextant"
author = "the sextant developers"
release = "0.1.0"
extensions = ["myst_parser", "sphinx.ext.autodoc", "sphinx.ext.napoleon", "sphinx.ext.mathjax"]
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence"]
myst_heading_anchors = 3
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
master_doc = "index"
exclude_patterns = ["_build"]
html_theme = "alabaster"
html_static_path = []
autodoc_default_options = {"members": True, "undoc-members": False}
autodoc_typehints = "none"
# Links to the repository's source files (README.md, examples/...) from these pages
# point outside the site: they are not cross-references.
suppress_warnings = ["myst.xref_missing"]
