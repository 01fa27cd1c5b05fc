"""The ``ctrkit`` command line: main.py (parser, dispatch, exit statuses), one
module per command, common.py (parsing helpers). The entry point is
``ctrkit.cli.main:main``."""
