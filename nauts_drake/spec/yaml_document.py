"""Reads a YAML config document and checks it against a dataclass schema, naming where it fails.

`pydrake.common.yaml.yaml_load_typed` does the actual loading; its errors do not always say
which field or file was wrong ("invalid literal for int()"), and it lets the last of two
duplicate keys win in silence. So a document goes through these steps first, and each reports
its first problem as `SpecError("file:line: field 'a.b.c': ...")`:

1. `ReadYamlDocument`: the file is text (not binary), valid YAML, not empty, and no mapping at
   any depth repeats a key (both lines named).
2. `ApplyOverrides`: `a.b.c=VALUE` overrides (`--set` on the command line) replace or add nodes
   of the document; their nodes are marked with the override's text, so an error in one names
   the override instead of a line.
3. `CheckAgainstSchema`: every field exists, has the right shape and type, floats are finite,
   and only tagged-variant fields carry a block tag (`!GoToGoal`).

Understood schema types: dataclasses, Drake's bound config structs (they list `__fields__`),
`A | B` tagged variants of dataclasses (YAML tag `!A`), `X | None`, `list[T]`, `dict[str, T]`,
`float`, `int`, `bool`, `str`.
"""

from __future__ import annotations

import dataclasses as dc
import math
import re
import types
import typing
from collections.abc import Iterable, Mapping

import yaml


class SpecError(ValueError):
    """A diagram spec (or another YAML config) is invalid; the message names file and field."""


# --- 1. Reading ----------------------------------------------------------------------------

MAX_SPEC_BYTES = 1_000_000
"""Largest spec file read (the shipped ones are under 3 kB; PyYAML composes in pure Python, and
a 50 MB file of list items took over 300 s and 1.4 GB)."""


def ReadSpecBytes(path, what: str = "diagram spec") -> bytes:
    """A spec file's bytes, at most `MAX_SPEC_BYTES` (an endless input such as /dev/zero is
    refused after reading that much, not read until memory runs out)."""
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_SPEC_BYTES + 1)
    except OSError as e:
        raise SpecError(f"{path}: cannot read {what}: {e.strerror}") from e
    if len(data) > MAX_SPEC_BYTES:
        raise SpecError(f"{path}: larger than {MAX_SPEC_BYTES:,} bytes; not a {what}")
    return data


def ReadYamlDocument(data: bytes, filename: str, what: str = "diagram spec") -> yaml.Node:
    """The composed node tree of one YAML document held in `data` (a file's bytes). Anchors and
    aliases are refused: a spec says each value where it applies (and an alias bomb of a
    kilobyte expands exponentially)."""
    if len(data) > MAX_SPEC_BYTES:
        raise SpecError(f"{filename}: larger than {MAX_SPEC_BYTES:,} bytes; not a {what}")
    nul = data.find(b"\0")
    if nul >= 0:
        raise SpecError(f"{filename}: not a YAML text file (binary content at byte {nul})")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise SpecError(f"{filename}: not a YAML text file (not UTF-8 at byte {e.start})") from e
    try:
        root = yaml.compose(text)
    except yaml.YAMLError as e:
        raise SpecError(f"{filename}: not valid YAML: {_OneLine(e)}") from e
    if root is None:
        raise SpecError(f"{filename}: empty {what} (no fields; the file holds only comments or "
                        "whitespace)")
    _CheckDuplicateKeys(root, "", filename, set())
    return root


def _CheckDuplicateKeys(node: yaml.Node, path: str, filename: str, seen: set[int]) -> None:
    # Each node is visited once: a node met twice is an alias, refused where it is used (so the
    # walk stays linear in the file).
    seen.add(id(node))
    if isinstance(node, yaml.MappingNode):
        first: dict[str, yaml.Node] = {}
        for key, child in node.value:
            name = str(key.value)
            child_path = f"{path}.{name}" if path else name
            if name in first:
                _Fail(key, child_path, filename,
                      f"duplicate key (first at {Where(first[name], filename)}, again at "
                      f"{Where(key, filename)}); a key may appear once")
            first[name] = key
            _RefuseAlias(child, key, child_path, filename, seen)
            _CheckDuplicateKeys(child, child_path, filename, seen)
    elif isinstance(node, yaml.SequenceNode):
        for k, child in enumerate(node.value):
            _RefuseAlias(child, node, f"{path}[{k}]", filename, seen)
            _CheckDuplicateKeys(child, f"{path}[{k}]", filename, seen)


def _RefuseAlias(node: yaml.Node, where: yaml.Node, path: str, filename: str,
                 seen: set[int]) -> None:
    if id(node) in seen:
        _Fail(where, path, filename, "a YAML alias (*name) repeats a node; aliases and anchors "
              "are not supported in a spec: write the value out")


# --- 2. Overrides ---------------------------------------------------------------------------

_OVERRIDE_MARK = "--set "
Overrides = Iterable[str | tuple[str, str]] | Mapping[str, typing.Any] | None
"""Strings "field=VALUE", (label, "field=VALUE") pairs, or a mapping field -> Python value."""
_PART = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)$")


def ParseOverrides(overrides: Overrides) -> list[tuple[str, str, str]]:
    """(dotted field, value as YAML text, the label errors name it by) for each override.

    Strings are "a.b[2].c=VALUE" with VALUE in YAML (`[30, 5]`, `0.5`, `!GoToGoal {}`), labelled
    "--set a.b[2].c=VALUE"; a (label, string) pair names its own label (the CLI's `--seed 3`
    is `("--seed 3", "scenario.seed=3")`); a mapping gives dotted fields to Python values
    (lists, numbers, strings, dicts)."""
    if overrides is None:
        return []
    parsed = []
    if isinstance(overrides, Mapping):
        for field, value in overrides.items():
            text = yaml.safe_dump(value, default_flow_style=True).strip()
            text = text.removesuffix("\n...").strip()
            parsed.append((str(field), text, f"{_OVERRIDE_MARK}{field}={text}"))
        return parsed
    for item in overrides:
        label, item = item if isinstance(item, tuple) else (f"{_OVERRIDE_MARK}{item}", item)
        field, sep, value = str(item).partition("=")
        if not sep or not field.strip():
            raise SpecError(f"{label}: expected FIELD=VALUE, e.g. "
                            "scenario.goal=[30,5] or controller.cruise_speed=0.5")
        parsed.append((field.strip(), value.strip(), label))
    return parsed


def ApplyOverrides(root: yaml.Node, overrides: Overrides) -> yaml.Node:
    """`root` with each override's value node put at its dotted field (created if absent).

    Mappings on the way keep their tags, so `controller.cruise_speed=0.5` changes one field of
    whatever controller block the document names; `controller=!ScriptedTwist {}` swaps it."""
    for field, value_text, label in ParseOverrides(overrides):
        try:
            value = yaml.compose(value_text) if value_text else yaml.ScalarNode(
                "tag:yaml.org,2002:null", "")
        except yaml.YAMLError as e:
            raise SpecError(f"{label}: the value is not valid YAML: {_OneLine(e)}") from e
        if value is None:
            value = yaml.ScalarNode("tag:yaml.org,2002:null", "")
        # Aliases first: marking walks every node, which an alias bomb makes exponential and a
        # recursive alias endless.
        _CheckDuplicateKeys(value, field, label, set())
        _Mark(value, label)
        _Put(root, _SplitField(field, label), value, label)
    return root


def _SplitField(field: str, label: str) -> list[str | int]:
    parts: list[str | int] = []
    for piece in field.split("."):
        match = _PART.match(piece)
        if match is None:
            raise SpecError(f"{label}: {field!r} is not a dotted field name (e.g. "
                            "scenario.terrain.patches[0].type)")
        parts.append(match.group(1))
        parts += [int(k) for k in re.findall(r"\[(\d+)\]", match.group(2))]
    return parts


def _Put(node: yaml.Node, parts: list[str | int], value: yaml.Node, label: str) -> None:
    walked = ""
    for k, part in enumerate(parts):
        last = k == len(parts) - 1
        if isinstance(part, int):
            if not isinstance(node, yaml.SequenceNode) or part >= len(node.value):
                size = len(node.value) if isinstance(node, yaml.SequenceNode) else 0
                raise SpecError(f"{label}: field '{walked}' has no item [{part}] (it has "
                                f"{size})")
            if last:
                node.value[part] = value
                return
            node = node.value[part]
            walked += f"[{part}]"
            continue
        if not isinstance(node, yaml.MappingNode):
            raise SpecError(f"{label}: field '{walked}' is not a mapping, so it has no "
                            f"field '{part}'")
        walked = f"{walked}.{part}" if walked else part
        child = next((c for key, c in node.value if key.value == part), None)
        if last:
            node.value = [(key, c) for key, c in node.value if key.value != part]
            node.value.append((_Marked(yaml.ScalarNode("tag:yaml.org,2002:str", part), label),
                               value))
            return
        if child is None:
            child = _Marked(yaml.MappingNode("tag:yaml.org,2002:map", []), label)
            node.value.append((_Marked(yaml.ScalarNode("tag:yaml.org,2002:str", part), label),
                               child))
        node = child


def _Mark(node: yaml.Node, label: str) -> None:
    _Marked(node, label)
    if isinstance(node, yaml.MappingNode):
        for key, child in node.value:
            _Mark(key, label)
            _Mark(child, label)
    elif isinstance(node, yaml.SequenceNode):
        for child in node.value:
            _Mark(child, label)


def _Marked(node: yaml.Node, label: str) -> yaml.Node:
    mark = yaml.Mark(label, 0, 0, 0, None, None)
    mark.override = True
    node.start_mark = node.end_mark = mark
    return node


def DumpDocument(root: yaml.Node) -> str:
    """The node tree as YAML text again (for `yaml_load_typed`)."""
    return yaml.serialize(root)


# --- Locations -----------------------------------------------------------------------------


def Where(node: yaml.Node, filename: str) -> str:
    """"file:line" of a node, or the override that made it."""
    if getattr(node.start_mark, "override", False):
        return node.start_mark.name
    return f"{filename}:{node.start_mark.line + 1}"


def FieldLocations(root: yaml.Node, filename: str) -> dict[str, str]:
    """Dotted field -> where its value is written, for every field of the document."""
    found: dict[str, str] = {}

    def walk(node: yaml.Node, path: str) -> None:
        if path:
            found[path] = Where(node, filename)
        if isinstance(node, yaml.MappingNode):
            for key, child in node.value:
                walk(child, f"{path}.{key.value}" if path else str(key.value))
        elif isinstance(node, yaml.SequenceNode):
            for k, child in enumerate(node.value):
                walk(child, f"{path}[{k}]")

    walk(root, "")
    return found


# --- 3. Schema ------------------------------------------------------------------------------


def CheckAgainstSchema(root: yaml.Node, schema: type, filename: str) -> None:
    """Raises `SpecError` at the first field of the document that does not fit `schema`."""
    _check(root, schema, "", filename)


def _fields_of(schema: type) -> dict[str, typing.Any] | None:
    if dc.is_dataclass(schema):
        hints = typing.get_type_hints(schema)
        return {f.name: hints[f.name] for f in dc.fields(schema)}
    drake_fields = getattr(schema, "__fields__", None)
    if isinstance(drake_fields, tuple):
        return {f.name: f.type for f in drake_fields}
    return None


def _Fail(node: yaml.Node, path: str, filename: str, message: str) -> typing.NoReturn:
    name = path or "<document>"
    raise SpecError(f"{Where(node, filename)}: field '{name}': {message}")


def _LocalTag(node: yaml.Node) -> str | None:
    """The node's `!Tag`, if it has one (`!!str` style standard tags are not block tags)."""
    tag = node.tag or ""
    return tag if tag.startswith("!") and not tag.startswith("!!") else None


def _check(node: yaml.Node, schema: typing.Any, path: str, filename: str,
           tag_allowed: bool = False) -> None:
    origin = typing.get_origin(schema)
    if origin in (typing.Union, types.UnionType):
        _check_union(node, typing.get_args(schema), path, filename)
        return
    fields = _fields_of(schema)
    if fields is not None:
        _check_struct(node, schema, fields, path, filename, tag_allowed)
        return
    if _LocalTag(node) is not None:
        _Fail(node, path, filename, f"this field takes no tag ({_LocalTag(node)}); write the "
              "plain value")
    if origin is list:
        if not isinstance(node, yaml.SequenceNode):
            _Fail(node, path, filename, f"expected a list, got {_show(node)}")
        (item,) = typing.get_args(schema)
        for k, child in enumerate(node.value):
            _check(child, item, f"{path}[{k}]", filename)
        return
    if origin is dict:
        if not isinstance(node, yaml.MappingNode):
            _Fail(node, path, filename, f"expected a mapping, got {_show(node)}")
        _, value_type = typing.get_args(schema)
        for key, child in node.value:
            _check(child, value_type, f"{path}.{key.value}" if path else key.value, filename)
        return
    _check_scalar(node, schema, path, filename)


def _check_struct(node: yaml.Node, schema: type, fields: dict[str, typing.Any], path: str,
                  filename: str, tag_allowed: bool) -> None:
    if not isinstance(node, yaml.MappingNode):
        _Fail(node, path, filename, f"expected a mapping for {schema.__name__}, got {_show(node)}")
    if not tag_allowed and _LocalTag(node) is not None:
        _Fail(node, path, filename, f"this field takes no block tag ({node.tag}); it is always "
              f"a {schema.__name__}")
    for key, child in node.value:
        name = key.value
        child_path = f"{path}.{name}" if path else name
        if name not in fields:
            known = ", ".join(fields)
            _Fail(key, child_path, filename,
                  f"unknown field for {schema.__name__} (known fields: {known})")
        _check(child, fields[name], child_path, filename)


def _check_union(node: yaml.Node, options: tuple, path: str, filename: str) -> None:
    if type(None) in options:
        if isinstance(node, yaml.ScalarNode) and node.value in ("", "null", "~"):
            return
        options = tuple(o for o in options if o is not type(None))
        if len(options) == 1:
            _check(node, options[0], path, filename)
            return
    tag = _LocalTag(node)
    names = [getattr(o, "__name__", str(o)) for o in options]
    if tag is None:
        # Untagged: yaml_load_typed reads the first alternative.
        _check(node, options[0], path, filename)
        return
    for option, name in zip(options, names, strict=True):
        if tag[1:] == name:
            _check(node, option, path, filename, tag_allowed=True)
            return
    _Fail(node, path, filename, f"unknown block tag {tag}; expected one of "
          + ", ".join(f"!{n}" for n in names))


_BOOL_WORDS = {"true", "false", "True", "False", "TRUE", "FALSE"}


def _check_scalar(node: yaml.Node, schema: typing.Any, path: str, filename: str) -> None:
    if not isinstance(node, yaml.ScalarNode):
        _Fail(node, path, filename, f"expected a {getattr(schema, '__name__', schema)}, "
              f"got {_show(node)}")
    value = node.value
    if schema is bool:
        ok = value in _BOOL_WORDS
    elif schema is int:
        ok = _parses(int, value)
    elif schema is float:
        number = _YamlFloat(value)
        if number is not None and not math.isfinite(number):
            _Fail(node, path, filename, f"expected a finite float, got {value!r}")
        ok = number is not None
    elif schema is str:
        ok = True
    else:
        raise TypeError(f"schema type {schema!r} at '{path}' is not supported by the checker")
    if not ok:
        _Fail(node, path, filename, f"expected a {schema.__name__}, got {value!r}")


def _YamlFloat(value: str) -> float | None:
    if value in _BOOL_WORDS:
        return None
    lowered = value.lower()
    if lowered in (".nan", "nan"):
        return math.nan
    if lowered.lstrip("+-") in (".inf", "inf", "infinity"):
        return -math.inf if lowered.startswith("-") else math.inf
    try:
        return float(value)
    except ValueError:
        return None


def _parses(kind: type, value: str) -> bool:
    try:
        kind(value)
    except ValueError:
        return False
    return True


def _show(node: yaml.Node) -> str:
    if isinstance(node, yaml.ScalarNode):
        return repr(node.value)
    return "a list" if isinstance(node, yaml.SequenceNode) else "a mapping"


def _OneLine(error: Exception) -> str:
    return " ".join(str(error).split())
