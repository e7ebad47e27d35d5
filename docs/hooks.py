"""MkDocs hooks: the pages that are generated from the code, so that they cannot drift.

- ``<!-- scenario-reference -->`` (in ``scenario.md``) becomes the tables of every
  scenario key (``docs/gen_scenario_reference.py``);
- ``<!-- scenario-template -->`` becomes the default scenario as TOML;
- ``<!-- cli-help COMMAND -->`` becomes the output of ``tetherdeploy COMMAND --help``
  (``<!-- cli-help -->`` alone: ``tetherdeploy --help``);
- ``<!-- model-capabilities -->`` (in ``models.md``) becomes the table of every
  registered model's capabilities (:data:`tetherdeploy.core.models.REGISTRY`).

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


def _capability_table() -> str:
    from tetherdeploy.core.models import models

    rows = [m for m in models()]
    keys = [k for k in rows[0].capabilities.table() if k != "refused_errors"]
    head = "| model | " + " | ".join(f"`{k}`" for k in keys) + " | refused errors |"
    lines = [head, "|" + "---|" * (len(keys) + 2)]
    for m in rows:
        caps = m.capabilities.table()
        refused = ", ".join(f"`errors.{k}`" for k, _ in caps["refused_errors"]) or "none"
        lines.append(f"| `{m.name}` | " + " | ".join("yes" if caps[k] else "no" for k in keys)
                     + f" | {refused} |")
    return "\n".join(lines)


def on_page_markdown(markdown: str, page, config, files) -> str:
    """Replace the generated blocks of a page (MkDocs ``on_page_markdown`` event)."""
    if "<!-- scenario-reference -->" in markdown:
        markdown = markdown.replace("<!-- scenario-reference -->",
                                    _generator().scenario_reference_markdown())
    if "<!-- scenario-template -->" in markdown:
        markdown = markdown.replace(
            "<!-- scenario-template -->",
            "```toml\n" + _generator().scenario_template_toml().rstrip() + "\n```")
    if "<!-- model-capabilities -->" in markdown:
        markdown = markdown.replace("<!-- model-capabilities -->", _capability_table())
    return _CLI_HELP.sub(lambda m: _help(m.group(1) or ""), markdown)
