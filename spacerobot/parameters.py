"""Named scalar parameters of the core's configuration objects, declared once.

A block's configuration (a frozen dataclass tree: ``PlantConfig`` holds a ``RobotDescription``
holding ``Link`` s holding ``RigidBody`` s ...) is exposed to FMI as flat scalars
(``link2.Iyy``, ``q0.th1``, ``mode``). Each scalar is declared once, as a ``Parameter``: its
name, unit, description, current value and *path* into the tree (field names and sequence
indices). From that one declaration follow

* the defaults of the FMU variables (``values``),
* their units and descriptions (the table itself),
* and the way back, flat values -> configuration (``apply``): the tree is rebuilt with the
  given values at their paths, so the dataclasses' own validation runs on the result.

Adding a parameter therefore means adding one ``Parameter`` to a block's table.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

Path = tuple  # of str (a dataclass field) and int (an index into a tuple or array)


class ParameterError(ValueError):
    """A parameter is invalid or unknown; the message names it, its value and the rule."""


@dataclass(frozen=True)
class Parameter:
    """One scalar parameter: FMU name, unit ("" or "1" if none), description, value, path."""

    name: str
    unit: str
    description: str
    value: float | str | bool
    path: Path


def values(table: Iterable[Parameter]) -> dict[str, Any]:
    """``{name: value}`` in declaration order (the order of the FMU variables)."""
    return {p.name: p.value for p in table}


def prefixed(table: Iterable[Parameter], prefix: str, path: Path, text: str = "") -> list[Parameter]:
    """The same parameters under ``prefix`` + name, nested at ``path``, description prefixed."""
    return [dataclasses.replace(p, name=prefix + p.name, path=path + p.path,
                                description=text + p.description) for p in table]


def apply(obj, table: Sequence[Parameter], given: Mapping[str, Any]):
    """Return ``obj`` rebuilt with ``given`` values at their declared paths.

    Raises ParameterError for a name that is not in ``table`` and for a value of the wrong kind
    (a string for a number ...); the rebuilt dataclasses validate themselves.
    """
    by_name = {p.name: p for p in table}
    unknown = [name for name in given if name not in by_name]
    if unknown:
        raise ParameterError(f"{unknown[0]}: not a parameter of this block "
                             f"(known: {', '.join(list(by_name)[:6])}, ...)")
    tree = _tree(obj)
    for name, value in given.items():
        p = by_name[name]
        _set(tree, p.path, _coerce(name, value, p.value))
    return _build(obj, tree)


def _coerce(name: str, value, template):
    if isinstance(template, bool):
        if not isinstance(value, (bool, np.bool_)):
            raise ParameterError(f"{name} = {value!r}: must be a Boolean")
        return bool(value)
    if isinstance(template, str):
        if not isinstance(value, str):
            raise ParameterError(f"{name} = {value!r}: must be a string")
        return value
    if isinstance(value, (bool, np.bool_, str)):
        raise ParameterError(f"{name} = {value!r}: must be a real number")
    return float(value)


def _tree(obj):
    """A mutable copy of a dataclass tree: dataclasses -> dicts, tuples/arrays -> lists."""
    if dataclasses.is_dataclass(obj):
        return {f.name: _tree(getattr(obj, f.name)) for f in dataclasses.fields(obj) if f.init}
    if isinstance(obj, (tuple, list, np.ndarray)):
        return [_tree(v) for v in obj]
    return obj


def _set(tree, path: Path, value) -> None:
    for key in path[:-1]:
        tree = tree[key]
    tree[path[-1]] = value


def _build(template, tree):
    """Rebuild an object shaped like ``template`` from ``tree`` (the inverse of ``_tree``)."""
    if dataclasses.is_dataclass(template):
        kwargs = {f.name: _build(getattr(template, f.name), tree[f.name])
                  for f in dataclasses.fields(template) if f.init}
        return type(template)(**kwargs)
    if isinstance(template, np.ndarray):
        return np.array(tree, dtype=template.dtype)
    if isinstance(template, (tuple, list)):
        items = [_build(t, v) for t, v in zip(template, tree)]
        return type(template)(items)
    return tree
