"""Sphinx configuration of the API reference (``make docs``): built from the package's docstrings."""

project = "pipeline"
author = "the pipeline team"
extensions = ["sphinx.ext.autodoc", "sphinx.ext.autosummary", "sphinx.ext.napoleon", "sphinx.ext.viewcode"]
autosummary_generate = True
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": True}
autodoc_typehints = "description"
# A name the packages re-export (pipeline.scene.Frame is pipeline.scene.frame.Frame) has two targets: either will do.
suppress_warnings = ["ref.python"]
autodoc_member_order = "bysource"
html_theme = "alabaster"
exclude_patterns = ["_build"]
