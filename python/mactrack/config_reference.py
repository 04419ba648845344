"""The configuration reference, written from the settings themselves: the sections of
:mod:`mactrack.config`, their fields' metadata (kind, what is allowed with the unit in
brackets, ``doc``), the path kinds, the skid terms and the checks before a run.

:func:`defaults_toml` is ``mactrack config --defaults``: a complete, commented configuration
of every key at its default, which loads as :class:`~mactrack.config.Config` ``()`` does.
:func:`reference_markdown` is docs/configuration.md (a test holds the committed page equal to
it; ``mactrack config --markdown > docs/configuration.md`` writes it).
"""

from __future__ import annotations

import dataclasses
import re
import textwrap
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from mactrack.config import (
    PATH_KEYS,
    PATH_KINDS,
    SECTIONS,
    SKID_TERM_DOCS,
    SKID_TERM_KEYS,
    SUBSECTIONS,
    Config,
    PathConfig,
)
from mactrack.feasibility import CHECKS

#: Every table with its dataclass, a section's tables (``sensors.imu``) right after it.
_TABLES: dict[str, type] = {
    name: cls
    for section, parent in SECTIONS.items()
    for name, cls in [(section, parent)]
    + [(sub, c) for sub, c in SUBSECTIONS.items() if sub.split(".")[0] == section]
}
#: Sections absent by default, and every table inside a section: written commented out.
_ABSENT_SECTIONS = {section for section in SECTIONS if getattr(Config(), section) is None} | set(
    SUBSECTIONS
)
#: Example values of keys whose default is to be absent or empty.
_EXAMPLES: dict[str, Any] = {
    "path.points": [[2.0, 0.0], [4.0, 0.0], [4.0, 3.0], [0.0, 3.0], [0.0, 0.0]],
    "path.file": "points.csv",
}
#: One example of each skid term kind, its keys in the order of SKID_TERM_KEYS.
_TERM_EXAMPLES: dict[str, dict[str, Any]] = {
    "constant": {"value": 0.03},
    "sine": {"amplitude": 0.05, "omega": 0.5, "phase": 0.0},
    "steps": {"times": [20.0, 50.0], "values": [0.0, 0.07, -0.05]},
    "csv": {"file": "eta.csv"},
}
_WIDTH = 96

_HEADER = """\
mactrack configuration: every key at its default (`mactrack config --defaults`).
Units are SI (m, s, rad, m/s, rad/s) unless a key ends in _deg; a key left out takes the
default shown. A file needs a [path] with its kind; everything else is optional. Commented
keys are absent by default. The reference: docs/configuration.md."""


@dataclasses.dataclass(frozen=True)
class Key:
    """One key of a section as the reference shows it."""

    section: str
    name: str
    kind: str
    default: Any
    expected: str
    doc: str

    @property
    def unit(self) -> str:
        """The unit: the last bracketed group of ``expected`` (empty for none)."""
        groups = re.findall(r"\[([^\[\]]*)\]", self.expected)
        return groups[-1] if groups else ""

    @property
    def allowed(self) -> str:
        """What is allowed; for a choice, its options."""
        if self.kind.startswith("choice:"):
            return " | ".join(f'"{o}"' for o in self.kind.split(":", 1)[1].split(","))
        return self.expected


def section_keys(section: str) -> list[Key]:
    """The keys of ``section`` that carry metadata, in their declaration order."""
    keys = []
    for f in dataclasses.fields(_TABLES[section]):
        if not f.metadata:
            continue
        keys.append(
            Key(
                section,
                f.name,
                f.metadata["kind"],
                f.default,
                f.metadata["expected"],
                f.metadata.get("doc", ""),
            )
        )
    return keys


def section_doc(section: str) -> str:
    """The first paragraph of a section's docstring, without its ``[name]:`` head."""
    doc = (_TABLES[section].__doc__ or "").split("\n\n")[0]
    doc = " ".join(doc.split())
    doc = re.sub(r"^``\[[\w.]+\]``: ", "", doc)
    doc = re.sub(r"``([^`]*)``", r"\1", doc)
    return doc[:1].upper() + doc[1:]


# --------------------------------------------------------------------------- TOML


def toml_value(value: Any) -> str:
    """A value written as TOML."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str | Path):
        return '"' + str(value).replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list | tuple):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _comment(text: str, indent: str = "") -> list[str]:
    return textwrap.wrap(
        text, _WIDTH, initial_indent=f"{indent}# ", subsequent_indent=f"{indent}#   "
    )


def _key_lines(key: Key, active: bool, documented: bool = True) -> list[str]:
    lines = []
    if documented:
        allowed = f"Allowed: {key.allowed}." if key.allowed else ""
        lines += _comment(f"{key.name}: {key.doc}. {allowed}".strip())
    example = _EXAMPLES.get(f"{key.section}.{key.name}")
    if key.default is None and example is None:
        lines.append(f"# {key.name} is absent by default")
    elif active and key.default not in ((),):
        lines.append(f"{key.name} = {toml_value(key.default)}")
    else:
        value = key.default if example is None else example
        lines.append(f"# {key.name} = {toml_value(value)}")
    return lines


def _path_lines() -> list[str]:
    keys = {k.name: k for k in section_keys("path")}
    default_kind = PathConfig.kind
    lines = _key_lines(keys["kind"], active=True)
    documented = set()
    for kind, used in PATH_KEYS.items():
        lines.append("")
        lines += _comment(f'kind = "{kind}": {PATH_KINDS[kind]}.')
        for name in used:
            lines += _key_lines(keys[name], kind == default_kind, name not in documented)
            documented.add(name)
    return lines


def _skid_lines() -> list[str]:
    lines = []
    for key in section_keys("skid"):
        lines += _key_lines(key, active=True)
    lines += _comment(
        "terms: eta(t) [m/s], positive to the robot's right, is the sum of the terms "
        "(none by default: no skid); each term is a table with its kind:"
    )
    for kind, doc in SKID_TERM_DOCS.items():
        lines += textwrap.wrap(
            f"{_term_example(kind)}: {doc}",
            _WIDTH,
            initial_indent="#   ",
            subsequent_indent="#       ",
        )
    lines.append("terms = []")
    return lines


def _term_example(kind: str) -> str:
    example = _TERM_EXAMPLES[kind]
    assert list(example) == list(SKID_TERM_KEYS[kind]), kind
    keys = ", ".join(f"{k} = {toml_value(v)}" for k, v in example.items())
    return f'{{ kind = "{kind}", {keys} }}'


def defaults_toml() -> str:
    """The complete commented configuration of every key at its default."""
    lines = [f"# {line}" if line else "#" for line in _HEADER.splitlines()]
    for section in _TABLES:
        lines.append("")
        absent = section in _ABSENT_SECTIONS
        if absent:
            lines += _comment(f"[{section}] is absent by default: {section_doc(section)}")
            lines.append(f"# [{section}]")
        else:
            lines.append(f"[{section}]")
            lines += _comment(section_doc(section))
        if section == "path":
            lines += _path_lines()
        elif section == "skid":
            lines += _skid_lines()
        else:
            for key in section_keys(section):
                lines += _key_lines(key, active=not absent)
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------- Markdown


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def _default_cell(key: Key) -> str:
    if key.default is None or key.default == ():
        return "absent"
    return f"`{toml_value(key.default)}`"


def _table(rows: Iterator[tuple[str, ...]], head: tuple[str, ...]) -> list[str]:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows]
    return lines


def _key_rows(section: str) -> Iterator[tuple[str, ...]]:
    for key in section_keys(section):
        meaning = key.doc
        if section == "path" and key.name != "kind":
            kinds = [kind for kind, used in PATH_KEYS.items() if key.name in used]
            meaning = f"({', '.join(kinds)}) {meaning}"
        yield (f"`{key.name}`", _default_cell(key), key.unit, key.allowed, meaning)


def reference_markdown() -> str:
    """docs/configuration.md."""
    out = [
        "# Configuration reference",
        "",
        "<!-- Generated by `mactrack config --markdown` from python/mactrack/config.py; "
        "do not edit by hand. -->",
        "",
        "A run is described by one TOML file: `mactrack simulate --config FILE`, `mactrack run "
        "--config FILE` and `mactrack config --check FILE` read it, and `mactrack config "
        "--defaults` prints every key at its default (at the end of this page). Units are SI "
        "(m, s, rad, m/s, rad/s) unless a key ends in `_deg`. A file needs a `[path]` with its "
        "`kind`; every other key is optional and takes the default below. Unknown sections "
        "and keys, wrong types, values out of range and keys that the chosen path kind or skid "
        "term does not use are errors naming the key, its value and what is allowed (exit "
        "status 2). docs/quickstart.md sets up a robot of one's own.",
    ]
    for section in _TABLES:
        out += ["", f"## `[{section}]`", "", section_doc(section) + "", ""]
        if section in _ABSENT_SECTIONS:
            out += ["Absent by default; with the section, each key takes its default.", ""]
        if section == "path":
            out += ["| kind | what it is | its keys |", "|---|---|---|"]
            out += [
                f"| `{kind}` | {_cell(PATH_KINDS[kind])} | "
                + ", ".join(f"`{k}`" for k in keys)
                + " |"
                for kind, keys in PATH_KEYS.items()
            ]
            out.append("")
        out += _table(_key_rows(section), ("key", "default", "unit", "allowed", "meaning"))
        if section == "skid":
            out += [
                "",
                "`terms` (default none: no skid): eta(t) [m/s], positive to the robot's right, "
                "is the sum of the terms, each a table with its kind:",
                "",
            ]
            out += _table(
                ((f"`{_term_example(k)}`", doc) for k, doc in SKID_TERM_DOCS.items()),
                ("term", "adds to eta(t)"),
            )
    out += [
        "",
        "## Checks before a run",
        "",
        "`mactrack simulate`, `mactrack run`, `mactrack config --check`, and `compare`, "
        "`sweep` and `physics` with `--config`, sample the reference over the run and set "
        "what it asks of the robot against the bounds above (python/mactrack/feasibility.py; "
        "`physics` leaves out `[skid]`, which it does not run). A bound below what the run "
        "needs is an error (exit status 2, one line naming the key and the numbers); a demand "
        "that lasts a period, or a run that spoils its own figures, is one warning line; "
        "`--strict` makes warnings errors.",
        "",
    ]
    out += _table(
        ((f"`{c.key}`", c.needs, c.severity) for c in CHECKS),
        ("bound", "what the run needs of it", "beyond it"),
    )
    out += ["", "## Every key at its default", "", "```toml", defaults_toml().rstrip(), "```"]
    return "\n".join(out) + "\n"
