"""``.. dirinv-help:: [SUBCOMMAND ...]``: the command line's ``--help``, run at build time.

The text is what ``dirinv SUBCOMMAND --help`` prints, produced by the package's own parser
(``dirinv.cli.build_parser``) at 80 columns, so the manual cannot drift from the CLI.
"""

from __future__ import annotations

import argparse
import os
from typing import Any, Dict, List

from docutils import nodes
from docutils.parsers.rst import Directive
from sphinx.application import Sphinx

WIDTH = "80"


def _subparser(parser: argparse.ArgumentParser, path: List[str]) -> argparse.ArgumentParser:
    for word in path:
        subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        if not subs or word not in subs[0].choices:
            raise ValueError(f"dirinv has no subcommand {' '.join(path)!r}")
        parser = subs[0].choices[word]
    return parser


def help_text(path: List[str]) -> str:
    from dirinv.cli import build_parser

    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = WIDTH  # argparse's formatter reads the terminal width
    try:
        return _subparser(build_parser(), path).format_help()
    finally:
        if old is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = old


class DirinvHelp(Directive):
    optional_arguments = 3
    has_content = False

    def run(self) -> List[nodes.Node]:
        try:
            text = help_text(list(self.arguments))
        except ValueError as e:
            raise self.error(str(e)) from e
        block = nodes.literal_block(text, text)
        block["language"] = "text"
        return [block]


def setup(app: Sphinx) -> Dict[str, Any]:
    app.add_directive("dirinv-help", DirinvHelp)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
