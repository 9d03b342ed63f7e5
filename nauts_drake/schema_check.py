"""Checks a YAML document against a dataclass schema, naming the file, line and field at fault.

`pydrake.common.yaml.yaml_load_typed` does the actual loading; its errors do not always say
which field or file was wrong ("invalid literal for int()"). This walk runs first over the YAML
node tree and reports the first problem as `SpecError("file:line: field 'a.b.c': ...")`.

Understood schema types: dataclasses, Drake's bound config structs (they list `__fields__`),
`A | B` tagged variants of dataclasses (YAML tag `!A`), `X | None`, `list[T]`, `dict[str, T]`,
`float`, `int`, `bool`, `str`.
"""

from __future__ import annotations

import dataclasses as dc
import types
import typing

import yaml


class SpecError(ValueError):
    """A diagram spec (or another YAML config) is invalid; the message names file and field."""


def check_yaml_against_schema(text: str, schema: type, filename: str) -> None:
    """Raises `SpecError` at the first field of `text` that does not fit `schema`."""
    try:
        root = yaml.compose(text)
    except yaml.YAMLError as e:
        raise SpecError(f"{filename}: not valid YAML: {e}") from e
    if root is None:
        return  # an empty document takes every default
    _check(root, schema, "", filename)


def _fields_of(schema: type) -> dict[str, typing.Any] | None:
    if dc.is_dataclass(schema):
        hints = typing.get_type_hints(schema)
        return {f.name: hints[f.name] for f in dc.fields(schema)}
    drake_fields = getattr(schema, "__fields__", None)
    if isinstance(drake_fields, tuple):
        return {f.name: f.type for f in drake_fields}
    return None


def _fail(node: yaml.Node, path: str, filename: str, message: str) -> typing.NoReturn:
    where = f"{filename}:{node.start_mark.line + 1}"
    name = path or "<document>"
    raise SpecError(f"{where}: field '{name}': {message}")


def _check(node: yaml.Node, schema: typing.Any, path: str, filename: str,
           tag_allowed: bool = False) -> None:
    origin = typing.get_origin(schema)
    if origin in (typing.Union, types.UnionType):
        _check_union(node, typing.get_args(schema), path, filename)
        return
    if origin is list:
        if not isinstance(node, yaml.SequenceNode):
            _fail(node, path, filename, f"expected a list, got {_show(node)}")
        (item,) = typing.get_args(schema)
        for k, child in enumerate(node.value):
            _check(child, item, f"{path}[{k}]", filename)
        return
    if origin is dict:
        if not isinstance(node, yaml.MappingNode):
            _fail(node, path, filename, f"expected a mapping, got {_show(node)}")
        _, value_type = typing.get_args(schema)
        for key, child in node.value:
            _check(child, value_type, f"{path}.{key.value}" if path else key.value, filename)
        return
    fields = _fields_of(schema)
    if fields is not None:
        _check_struct(node, schema, fields, path, filename, tag_allowed)
        return
    _check_scalar(node, schema, path, filename)


def _check_struct(node: yaml.Node, schema: type, fields: dict[str, typing.Any], path: str,
                  filename: str, tag_allowed: bool) -> None:
    if not isinstance(node, yaml.MappingNode):
        _fail(node, path, filename, f"expected a mapping for {schema.__name__}, got {_show(node)}")
    if not tag_allowed and node.tag.startswith("!") and not node.tag.startswith("!!"):
        _fail(node, path, filename, f"this field takes no block tag ({node.tag}); it is always "
              f"a {schema.__name__}")
    for key, child in node.value:
        name = key.value
        child_path = f"{path}.{name}" if path else name
        if name not in fields:
            known = ", ".join(fields)
            _fail(key, child_path, filename,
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
    tag = node.tag if node.tag.startswith("!") and not node.tag.startswith("!!") else None
    names = [getattr(o, "__name__", str(o)) for o in options]
    if tag is None:
        # Untagged: yaml_load_typed reads the first alternative.
        _check(node, options[0], path, filename)
        return
    for option, name in zip(options, names, strict=True):
        if tag[1:] == name:
            _check(node, option, path, filename, tag_allowed=True)
            return
    _fail(node, path, filename, f"unknown block tag {tag}; expected one of "
          + ", ".join(f"!{n}" for n in names))


_BOOL_WORDS = {"true", "false", "True", "False", "TRUE", "FALSE"}


def _check_scalar(node: yaml.Node, schema: typing.Any, path: str, filename: str) -> None:
    if not isinstance(node, yaml.ScalarNode):
        _fail(node, path, filename, f"expected a {getattr(schema, '__name__', schema)}, "
              f"got {_show(node)}")
    value = node.value
    if schema is bool:
        ok = value in _BOOL_WORDS
    elif schema is int:
        ok = _parses(int, value)
    elif schema is float:
        ok = value not in _BOOL_WORDS and _parses(float, value)
    elif schema is str:
        ok = True
    else:
        raise TypeError(f"schema type {schema!r} at '{path}' is not supported by the checker")
    if not ok:
        _fail(node, path, filename, f"expected a {schema.__name__}, got {value!r}")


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
