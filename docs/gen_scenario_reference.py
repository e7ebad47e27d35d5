"""The scenario reference page, generated from the scenario's own definitions.

Every key of :func:`tetherdeploy.scenario.valid_keys` is listed with its unit, its
default and what is allowed, read from the field metadata of the section dataclasses
in :mod:`tetherdeploy.scenario` (``unit``, ``doc``, ``check``, ``choices``) and from the
``Attributes`` section of each dataclass's numpydoc docstring. The MkDocs hook
(``docs/hooks.py``) inserts the result into ``docs/scenario.md`` at build time, so the
page cannot drift from the code; ``tests/test_docs.py`` checks that every key is there.
"""

from __future__ import annotations

import dataclasses
import inspect
import math
import re
from typing import Any

#: What the distribution keys of ``[uncertainty]`` take (tetherdeploy.uncertainty).
_DISTRIBUTION = "a distribution (text, see below)"


def _attribute_docs(cls: type) -> dict[str, str]:
    """Return ``{field: text}`` from the ``Attributes`` section of a numpydoc docstring.

    Fields documented together (``pitch, roll : float``) are left out: their shared text
    names no single field, and the field's own ``doc`` metadata is used instead.
    """
    doc = inspect.getdoc(cls) or ""
    match = re.search(r"^Attributes\n-+\n(.*?)(?:\n\S[^\n]*\n-+\n|\Z)", doc, re.S | re.M)
    if not match:
        return {}
    out: dict[str, str] = {}
    names: list[str] = []
    for line in match.group(1).splitlines():
        if line and not line[0].isspace():  # "name : type" or "a, b : type"
            names = [n.strip() for n in line.split(":")[0].split(",")]
            if len(names) > 1:
                names = []
            for n in names:
                out[n] = ""
        elif line.strip() and names:
            for n in names:
                out[n] = (out[n] + " " + line.strip()).strip()
    return out


def _format_default(value: Any) -> str:
    if isinstance(value, str):
        return f'`"{value}"`'
    if isinstance(value, float) and math.isinf(value):
        return "`inf`" if value > 0 else "`-inf`"
    if isinstance(value, float):
        short = format(value, ".12g")
        return f"`{short}`" if float(short) == value else f"`{value!r}`"
    return f"`{value!r}`"


def _allowed(f: dataclasses.Field) -> str:
    from tetherdeploy import scenario

    kind = f.metadata.get("check", "")
    if kind == "choice":
        return "one of " + ", ".join(f'`"{c}"`' for c in f.metadata["choices"])
    if kind == "distribution":
        return _DISTRIBUTION
    if kind == "epoch":
        return str(f.metadata["allowed"])
    checks = getattr(scenario, "_CHECKS", {})
    if kind in checks:
        return str(checks[kind][1])
    return str(kind)


def _escape(text: str) -> str:
    """Make a docstring fragment safe inside a Markdown table cell."""
    return text.replace("``", "`").replace("|", "\\|")


def scenario_reference_markdown() -> str:
    """Return the Markdown tables of every scenario key, one table per section.

    Returns
    -------
    str
        A ``## [section]`` heading, the section's one-line summary and a table
        (key, unit, default, allowed, meaning) for every section of
        :data:`tetherdeploy.scenario.SECTIONS`, in the order the TOML is written.
    """
    from tetherdeploy.scenario import SECTIONS

    parts: list[str] = []
    for section, cls in SECTIONS.items():
        summary = (inspect.getdoc(cls) or "").split("\n\n")[0].replace("\n", " ")
        docs = _attribute_docs(cls)
        parts.append(f"## `[{section}]`\n\n{_escape(summary)}\n")
        parts.append("| key | unit | default | allowed | meaning |")
        parts.append("| --- | --- | --- | --- | --- |")
        for f in dataclasses.fields(cls):
            default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
            unit = f.metadata.get("unit", "") or "-"
            meaning = docs.get(f.name) or f.metadata.get("doc", "")
            parts.append(
                f"| `{section}.{f.name}` | {_escape(unit)} | {_format_default(default)} | "
                f"{_escape(_allowed(f))} | {_escape(meaning)} |"
            )
        parts.append("")
    return "\n".join(parts)


def scenario_template_toml() -> str:
    """Return the built-in default scenario as TOML, with units in comments.

    Returns
    -------
    str
        What ``tetherdeploy scenario`` prints with no options.
    """
    from tetherdeploy.scenario import Scenario

    return Scenario.default().to_toml()


if __name__ == "__main__":  # pragma: no cover
    print(scenario_reference_markdown())
