#!/usr/bin/env bash
# Builds the API reference (Sphinx, from the installed package's docstrings)
# into build/docs/index.html. Needs ctrkit with its docs extra:
#   pip install ".[docs]"
# Warnings are errors, so a broken docstring fails the build.
set -euo pipefail
cd "$(dirname "$0")/.."
python -c "import sphinx" 2>/dev/null || { echo "tools/build_docs.sh: needs Sphinx: pip install '.[docs]'" >&2; exit 1; }
python -m sphinx -E -W --keep-going -q -b html docs/api build/docs
echo "wrote build/docs/index.html"
