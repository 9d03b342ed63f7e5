"""Value-range checks: each config says what is wrong with its own fields; one walk collects them.

Types are the schema check's job (`nauts_drake.spec.yaml_document`); what a type cannot say
(a positive period, a list of three values, a name from a registry) is said by the config that
owns the field. A config dataclass opts in with a method

    def Problems(self) -> list[Problem]: ...

that returns `(field, message)` pairs, the field relative to the config itself (`"seed"`,
`"camera.width"`). `SpecProblems` walks a whole spec, children before their parent (a parent's
cross-field check may assume its children's own fields are sound), prefixes every field with
its dotted path, and adds one rule that holds for every block: a field named `period`,
`*_period` or `publish_rate` must be positive.
"""

from __future__ import annotations

import dataclasses as dc
from collections.abc import Callable
from typing import Any

Problem = tuple[str, str]
"""(dotted field, what is wrong with its value)."""


class Problems(list):
    """A list of `Problem`s with the helpers the configs' `Problems()` methods use."""

    def Need(self, ok: bool, field: str, message: str) -> None:
        """Records `message` for `field` unless `ok`."""
        if not ok:
            self.append((field, message))

    def Positive(self, config: Any, *names: str) -> None:
        for name in names:
            value = getattr(config, name)
            self.Need(value > 0, name, f"must be positive, got {value}")

    def NonNegative(self, config: Any, *names: str) -> None:
        for name in names:
            value = getattr(config, name)
            self.Need(value >= 0, name, f"must be >= 0, got {value}")

    def OneOf(self, config: Any, name: str, allowed: tuple[str, ...] | list[str]) -> None:
        self.InList(name, getattr(config, name), allowed)

    def InList(self, field: str, value: Any, allowed: tuple[str, ...] | list[str]) -> None:
        """`value` (of `field`, e.g. a list item "speeds[2].type") is one of `allowed`."""
        self.Need(value in allowed, field, f"must be one of {', '.join(allowed)}, got {value!r}")

    def Inside(self, prefix: str, problems: list[Problem]) -> None:
        """Adds a child's problems under `prefix` (`"avoid"` -> `"avoid.margin"`)."""
        self.extend((_Join(prefix, field), message) for field, message in problems)


def SpecProblems(spec: Any) -> list[Problem]:
    """Every `(dotted field, message)` of `spec`, children before parents, fields in
    declaration order (Drake's own config structs are checked by their owner's `Problems()`)."""
    found: list[Problem] = []

    def walk(value: Any, path: str) -> None:
        if dc.is_dataclass(value) and not isinstance(value, type):
            for f in dc.fields(value):
                child = getattr(value, f.name)
                child_path = _Join(path, f.name)
                if (_IsPeriod(f.name) and isinstance(child, int | float)
                        and not isinstance(child, bool) and not child > 0):
                    found.append((child_path, f"must be positive, got {child}"))
                walk(child, child_path)
            own = getattr(value, "Problems", None)
            if callable(own):
                found.extend((_Join(path, field), message) for field, message in own())
        elif isinstance(value, list):
            for k, item in enumerate(value):
                walk(item, f"{path}[{k}]")

    walk(spec, "")
    return found


def ResolveModelFiles(spec: Any, resolve: Callable[[str], tuple[str, str | None]]
                      ) -> list[Problem]:
    """Resolves, in place, every model file the spec's blocks will read, and returns
    `(dotted field, message)` for each that cannot be found.

    A config names its model-file fields with a method `def ModelFields(self) -> list[str]`
    (a `str` field or a `list[str]` field); `resolve(path)` gives the path to keep and what is
    wrong with it, or None (`nauts_drake.shipped.ModelPathResolver`)."""
    found: list[Problem] = []

    def keep(model: str, field: str) -> str:
        kept, problem = resolve(model)
        if problem is not None:
            found.append((field, problem))
        return kept

    _MapModelFields(spec, keep)
    return found


def ModelFiles(spec: Any) -> list[tuple[str, str]]:
    """`(dotted field, path)` of every model file the spec's blocks will read, in field order
    (the paths as the spec holds them: resolved, after `LoadDiagramSpec`)."""
    files: list[tuple[str, str]] = []

    def note(model: str, field: str) -> str:
        files.append((field, model))
        return model

    _MapModelFields(spec, note)
    return files


def _MapModelFields(spec: Any, visit: Callable[[str, str], str]) -> None:
    """Replaces, in place, each model-file path of the spec's configs (their `ModelFields()`)
    with `visit(path, dotted field)`."""

    def walk(value: Any, path: str) -> None:
        if dc.is_dataclass(value) and not isinstance(value, type):
            for f in dc.fields(value):
                walk(getattr(value, f.name), _Join(path, f.name))
            own = getattr(value, "ModelFields", None)
            for name in own() if callable(own) else ():
                field = getattr(value, name)
                if isinstance(field, list):
                    for k, item in enumerate(field):
                        field[k] = visit(item, _Join(path, f"{name}[{k}]"))
                else:
                    setattr(value, name, visit(field, _Join(path, name)))
        elif isinstance(value, list):
            for k, item in enumerate(value):
                walk(item, f"{path}[{k}]")

    walk(spec, "")


def _IsPeriod(name: str) -> bool:
    return name == "period" or name.endswith("_period") or name == "publish_rate"


def _Join(prefix: str, field: str) -> str:
    if not prefix:
        return field
    if not field:
        return prefix
    return f"{prefix}{field}" if field.startswith("[") else f"{prefix}.{field}"
