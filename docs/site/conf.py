"""Sphinx configuration of the API reference (make site)."""
import dftc

project = "dftc"
author = "the dftc authors"
release = dftc.__version__
extensions = ["sphinx.ext.autodoc", "numpydoc", "myst_parser"]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build"]
autodoc_member_order = "bysource"
autodoc_typehints = "none"
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
html_theme = "alabaster"
html_title = f"dftc {release}"
suppress_warnings = ["myst.header", "myst.xref_missing"]
