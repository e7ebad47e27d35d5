"""MkDocs hooks: the pages that are generated from the code, so that they cannot drift.

- ``<!-- scenario-reference -->`` (in ``scenario.md``) becomes the tables of every
  scenario key (``docs/gen_scenario_reference.py``);
- ``<!-- scenario-template -->`` becomes the default scenario as TOML;
- ``<!-- cli-help COMMAND -->`` becomes the output of ``tetherdeploy COMMAND --help``
  (``<!-- cli-help -->`` alone: ``tetherdeploy --help``).

The sources are imported from ``src/`` of this checkout (as ``paths: [src]`` does for
mkdocstrings), not from whatever tetherdeploy is installed.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import re
import sys
from functools import cache
from pathlib import Path

_DOCS = Path(__file__).resolve().parent
_SRC = _DOCS.parent / "src"
if str(_SRC) not in sys.path:
    sys.path.insert(0, str(_SRC))

_CLI_HELP = re.compile(r"<!-- cli-help(?: ([a-z]+))? -->")


def _generator():
    spec = importlib.util.spec_from_file_location("gen_scenario_reference",
                                                  _DOCS / "gen_scenario_reference.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@cache
def _parsers() -> dict[str, argparse.ArgumentParser]:
    os.environ["COLUMNS"] = "80"  # argparse wraps at the terminal width
    from tetherdeploy.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return {"": parser, **sub.choices}


def _help(command: str) -> str:
    parsers = _parsers()
    if command not in parsers:
        raise KeyError(f"<!-- cli-help {command} -->: no such tetherdeploy command")
    return "```text\n" + parsers[command].format_help().rstrip() + "\n```"


def on_page_markdown(markdown: str, page, config, files) -> str:
    """Replace the generated blocks of a page (MkDocs ``on_page_markdown`` event)."""
    if "<!-- scenario-reference -->" in markdown:
        markdown = markdown.replace("<!-- scenario-reference -->",
                                    _generator().scenario_reference_markdown())
    if "<!-- scenario-template -->" in markdown:
        markdown = markdown.replace(
            "<!-- scenario-template -->",
            "```toml\n" + _generator().scenario_template_toml().rstrip() + "\n```")
    return _CLI_HELP.sub(lambda m: _help(m.group(1) or ""), markdown)
