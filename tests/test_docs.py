"""The README is a front page, and the generated docs cover what the code defines.

- the README is at most 300 lines and starts with the two set-up commands CI runs;
- every command of the CLI parser is in the README's command table (and has a page);
- the scenario reference generated for the site lists every key of
  :func:`tetherdeploy.scenario.valid_keys`, with its unit and default;
- with MkDocs installed, the hook turns every generated block of the pages.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import re
from pathlib import Path

import pytest

from tetherdeploy.cli import build_parser
from tetherdeploy.scenario import SECTIONS, valid_keys

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = ROOT / "docs"
SETUP_COMMANDS = [
    "pip install . && tetherdeploy run",
    'pip install ".[test]" && python -m pytest -q',
]


def _load(name: str):
    spec = importlib.util.spec_from_file_location(name, DOCS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _commands() -> list[str]:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return list(sub.choices)


def _readme_table_commands(text: str) -> set[str]:
    """Return the commands named in the first column of the README's command table."""
    section = text.split("\n## Commands", 1)[1].split("\n## ", 1)[0]
    return set(re.findall(r"^\| `([a-z]+)` \|", section, re.M))


def test_readme_is_a_front_page_of_at_most_300_lines():
    lines = README.read_text(encoding="utf-8").splitlines()
    assert len(lines) <= 300, f"README.md has {len(lines)} lines"


def test_readme_starts_with_the_two_setup_commands():
    lines = README.read_text(encoding="utf-8").splitlines()
    content = [line for line in lines if line.strip()]
    assert content[0].startswith("# ")  # the title, then the commands at once
    assert content[1].startswith("```")
    assert content[2:4] == SETUP_COMMANDS
    assert content[4] == "```"


def test_every_cli_command_is_in_the_readme_table_and_has_a_page():
    commands = _commands()
    assert len(commands) >= 12
    in_table = _readme_table_commands(README.read_text(encoding="utf-8"))
    missing = [c for c in commands if c not in in_table]
    assert not missing, f"commands missing from the README's table: {missing}"
    assert not in_table - set(commands), "the README's table names a command the CLI lacks"
    pages = [c for c in commands if not (DOCS / "commands" / f"{c}.md").is_file()]
    assert not pages, f"commands without a page under docs/commands/: {pages}"
    for c in commands:
        assert f"<!-- cli-help {c} -->" in (DOCS / "commands" / f"{c}.md").read_text()


def test_the_scenario_reference_lists_every_key_with_its_unit_and_default():
    text = _load("gen_scenario_reference").scenario_reference_markdown()
    rows = {m.group(1): m.group(0) for m in re.finditer(r"^\| `([a-z_]+\.[a-z_]+)` \|.*$",
                                                        text, re.M)}
    keys = valid_keys()
    missing = [k for k in keys if k not in rows]
    assert not missing, f"keys missing from the scenario reference: {missing}"
    assert len(rows) == len(keys)
    for section, cls in SECTIONS.items():
        assert f"## `[{section}]`" in text
        for f in dataclasses.fields(cls):
            cells = [c.strip() for c in rows[f"{section}.{f.name}"].strip("|").split(" | ")]
            assert len(cells) == 5, cells
            assert cells[1] == (f.metadata["unit"] or "-")
            default = f.default
            if isinstance(default, str):
                assert cells[2] == f'`"{default}"`'
            else:
                assert float(cells[2].strip("`")) == float(default)
            assert cells[3] and cells[4], f"{section}.{f.name}: no allowed values or meaning"


def test_the_mkdocs_hook_fills_every_generated_block():
    pytest.importorskip("mkdocs")
    hooks = _load("hooks")
    page = (DOCS / "scenario.md").read_text(encoding="utf-8")
    out = hooks.on_page_markdown(page, None, None, None)
    assert "<!--" not in out
    assert all(f"`{k}`" in out for k in valid_keys())
    out = hooks.on_page_markdown("<!-- cli-help design -->", None, None, None)
    assert out.startswith("```text\nusage: tetherdeploy design")
    with pytest.raises(KeyError, match="nosuch"):
        hooks.on_page_markdown("<!-- cli-help nosuch -->", None, None, None)
