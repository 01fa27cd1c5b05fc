# Sphinx configuration of the API reference (tools/build_docs.sh builds it).
# The reference is generated from the docstrings of the installed package.
import ctrkit

project = "ctrkit"
release = ctrkit.__version__
extensions = ["sphinx.ext.autodoc", "sphinx.ext.napoleon", "sphinx.ext.viewcode"]
autodoc_member_order = "bysource"
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_typehints = "description"
napoleon_google_docstring = True
html_theme = "alabaster"
html_title = f"ctrkit {release} API reference"
exclude_patterns = ["_build"]
nitpicky = False
