"""Reading a case: the TOML file, the ``--set`` overrides applied over it, then validation
(``validate.py``); every problem names the file (or the command line) and the key."""
from __future__ import annotations

import copy
import re
import tomllib
from pathlib import Path
from typing import Any

from ..errors import CaseError
from .catalog import keys_by_section
from .model import Case
from .validate import Builder


def load_case(path, overrides=()) -> Case:
    """Read, override, validate: the Case of the TOML file ``path``; CaseError lists every
    problem found."""
    path = Path(path)
    source = str(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise CaseError([f"{source}: cannot read the case file: no such file"]) from None
    except IsADirectoryError:
        raise CaseError([f"{source}: cannot read the case file: it is a directory"]) from None
    except UnicodeDecodeError:
        raise CaseError([f"{source}: not a text file (expected UTF-8 TOML)"]) from None
    except OSError as err:
        raise CaseError([f"{source}: cannot read the case file: {err.strerror}"]) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise CaseError([f"{source}: {_toml_error_text(err, text)}"]) from None
    return case_from_dict(data, source=source, overrides=overrides, path=path)


def _toml_error_text(err: tomllib.TOMLDecodeError, text: str) -> str:
    msg = str(err)
    m = re.match(r"^(.*) \(at line (\d+), column (\d+)\)$", msg, re.S)
    if m:
        line, col, what = int(m.group(2)), int(m.group(3)), m.group(1)
    else:
        what = re.sub(r" \(at end of document\)$", "", msg)
        lines = text.split("\n")
        line, col = len(lines), len(lines[-1]) + 1
    what = what[:1].lower() + what[1:]
    return f"line {line}, column {col}: malformed TOML: {what}"


def parse_override(text: str) -> tuple[tuple[str, ...], Any]:
    """``"section.key=value"`` → ((section, key, …), value). The value is read as a TOML value
    (``0.36``, ``true``, ``[1.4, 1.7]``, ``"x"``); what is not TOML is taken as a plain
    string (``volume-uniform``). Nested keys (``paste.recipe.cement.volume_fraction``) work."""
    name, sep, raw = text.partition("=")
    keys = tuple(part.strip() for part in name.strip().split("."))
    if not sep or len(keys) < 2 or not all(keys):
        raise CaseError([f"--set {text!r}: expected section.key=value"])
    raw = raw.strip()
    try:
        parsed = tomllib.loads("v = " + raw)
        value = parsed["v"] if len(parsed) == 1 else raw  # "1\nx = 2" is not one value
    except tomllib.TOMLDecodeError:
        value = raw
    return keys, value


def case_from_dict(data: dict, source: str = "<options>", overrides=(), path=None) -> Case:
    """Validate ``data`` (as tomllib returns it), after applying ``overrides``
    (``section.key=value`` strings); problems name ``source``."""
    data = copy.deepcopy(data)
    problems: list[str] = []
    from_set: set[str] = set()
    for text in overrides:
        try:
            keys, value = parse_override(text)
        except CaseError as err:
            problems += err.problems
            continue
        trouble = _apply_override(data, keys, value)
        if trouble:
            problems.append(f"{source} (command line): {trouble}")
        from_set.add(".".join(keys[:2]))
    builder = Builder(source, path, from_set, problems)
    return builder.build(data, tuple(overrides))


def _apply_override(data: dict, keys: tuple[str, ...], value) -> str | None:
    node = data
    for depth, k in enumerate(keys[:-1]):
        if k not in node:
            default = None
            known = keys_by_section()
            if depth == 1 and keys[0] in known and k in known[keys[0]]:
                default = known[keys[0]][k][0].default
            node[k] = copy.deepcopy(default) if isinstance(default, dict) else {}
        if not isinstance(node[k], dict):
            return f"{'.'.join(keys[:depth + 1])}: is not a table, cannot set {'.'.join(keys)}"
        node = node[k]
    node[keys[-1]] = value
    return None

