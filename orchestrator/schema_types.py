"""The building blocks of the scenario schema: each type checks a value (one line per problem, "did you mean"
for unknown keys), exports itself as JSON Schema and describes itself for the reference. The loader and the
published JSON Schema use the same objects, so the two cannot disagree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from .errors import suggest

MISSING = object()


def _show(value) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _either(options) -> str:
    return " or ".join(str(o) for o in options)


@dataclass
class Type:
    """A value's type; ``check`` appends "where: problem" lines to ``problems``."""
    description: str = ""
    default: Any = MISSING

    def problem(self, value) -> str | None:  # the one-line text for a wrong value, or None
        return None

    def check(self, value, where: str, problems: list[str]) -> None:
        text = self.problem(value)
        if text:
            problems.append(f"{where}: {text}")

    def expected(self) -> str:
        return "a value"

    def json(self) -> dict:
        out = self._json()
        if self.description:
            out["description"] = self.description
        if self.default is not MISSING:
            out["default"] = self.default
        return out

    def _json(self) -> dict:
        return {}

    def children(self) -> dict[str, "Type"]:  # for the reference: named sub-keys
        return {}


@dataclass
class Number(Type):
    minimum: float | None = None
    exclusive_minimum: float | None = None
    maximum: float | None = None
    integer: bool = False
    finite: bool = True   # False: inf and nan pass (a parameter: the FMU's declared range decides)
    meaning: str = ""     # what the number is, for the message ("a number of volts >= 0")

    def expected(self) -> str:
        if self.meaning:
            return self.meaning
        noun = "integer" if self.integer else "number"
        if self.exclusive_minimum == 0 and self.maximum is None:
            return f"a positive {noun}"
        if self.minimum == 0 and self.maximum is None:
            return f"a non-negative {noun}"
        if self.integer and self.minimum == 1 and self.maximum is None:
            return "a positive integer"
        low = f" > {self.exclusive_minimum:g}" if self.exclusive_minimum is not None else \
            f" >= {self.minimum:g}" if self.minimum is not None else ""
        high = f" <= {self.maximum:g}" if self.maximum is not None else ""
        return f"a{'n' if self.integer else ''} {noun}{low}{' and' if low and high else ''}{high}"

    def problem(self, value):
        ok = isinstance(value, (int, float)) and not isinstance(value, bool) and \
            (math.isfinite(value) or not self.finite) and \
            (not self.integer or isinstance(value, int)) and \
            (self.minimum is None or value >= self.minimum) and \
            (self.exclusive_minimum is None or value > self.exclusive_minimum) and \
            (self.maximum is None or value <= self.maximum)
        return None if ok else f"expected {self.expected()}, got {_show(value)}"

    def _json(self):
        out = {"type": "integer" if self.integer else "number"}
        for key, bound in (("minimum", self.minimum), ("exclusiveMinimum", self.exclusive_minimum),
                           ("maximum", self.maximum)):
            if bound is not None:
                out[key] = bound
        return out


@dataclass
class Flag(Type):
    def expected(self):
        return "true or false"

    def problem(self, value):
        return None if isinstance(value, bool) else f"expected true or false, got {_show(value)}"

    def _json(self):
        return {"type": "boolean"}


@dataclass
class Text(Type):
    pattern: str | None = None  # a regular expression the text must match (JSON Schema "pattern")
    meaning: str = "a text"     # what the text names, for the message

    def expected(self):
        return self.meaning

    def problem(self, value):
        import re
        if not isinstance(value, str) or (self.pattern and not re.search(self.pattern, value)):
            return f"expected {self.meaning}, got {_show(value)}"
        return None

    def _json(self):
        return {"type": "string", **({"pattern": self.pattern} if self.pattern else {})}


@dataclass
class Null(Type):
    def expected(self):
        return "null"

    def problem(self, value):
        return None if value is None else f"expected null, got {_show(value)}"

    def _json(self):
        return {"type": "null"}


@dataclass
class Choice(Type):
    options: tuple = ()

    def expected(self):
        return _either(self.options)

    def problem(self, value):
        if any(value == o and type(value) is type(o) for o in self.options):
            return None
        hint = suggest(value, self.options) if isinstance(value, str) else ""
        return f"expected {self.expected()}, got {_show(value)}{hint}"

    def _json(self):
        return {"enum": list(self.options)}


@dataclass
class ListOf(Type):
    item: Type = field(default_factory=Type)
    min_items: int = 0
    exact: int | None = None  # exactly this many items

    def expected(self):
        count = f"{self.exact} " if self.exact is not None else "non-empty " if self.min_items else ""
        return f"a {count}list of {self.item.expected()}"

    def check(self, value, where, problems):
        if not isinstance(value, list) or len(value) < self.min_items or \
                (self.exact is not None and len(value) != self.exact):
            problems.append(f"{where}: expected {self.expected()}, got {_show(value)}")
            return
        for k, item in enumerate(value):
            self.item.check(item, f"{where}[{k}]", problems)

    def _json(self):
        out = {"type": "array", "items": self.item.json()}
        if self.min_items:
            out["minItems"] = self.min_items
        if self.exact is not None:
            out["minItems"] = out["maxItems"] = self.exact
        return out


@dataclass
class NumberArray(Type):
    """A vector [..] or a matrix [[..], [..]] of numbers (an FMU's array parameter, M[i,j] in FMI names)."""

    def expected(self):
        return "a (nested) list of numbers"

    def problem(self, value):
        number = Number(finite=False)  # as a single parameter: the FMU's declared range decides
        rows = value if isinstance(value, list) and value else None
        ok = rows is not None and (all(number.problem(x) is None for x in rows) or all(
            isinstance(r, list) and r and all(number.problem(x) is None for x in r) for r in rows))
        return None if ok else f"expected {self.expected()}, got {_show(value)}"

    def _json(self):
        numbers = {"type": "array", "items": {"type": "number"}, "minItems": 1}
        return {"type": "array", "minItems": 1, "items": {"anyOf": [{"type": "number"}, numbers]}}


@dataclass
class OneOf(Type):
    """The first alternative that accepts the value; the message names all of them (or ``meaning``)."""
    alternatives: tuple = ()
    meaning: str = ""

    def expected(self):
        return self.meaning or _either([a.expected() for a in self.alternatives])

    def check(self, value, where, problems):
        for alternative in self.alternatives:
            trial: list[str] = []
            alternative.check(value, where, trial)
            if not trial:
                return
        # a mapping or a list was meant: its own detailed problems say more than "expected this or that"
        shaped = [a for a in self.alternatives if isinstance(a, (Mapping, Tagged, ListOf)) and
                  isinstance(value, list if isinstance(a, ListOf) else dict)]
        trial = []
        if len(shaped) == 1:
            shaped[0].check(value, where, trial)
        if trial and not all(line.startswith(f"{where}: ") for line in trial):
            problems += trial  # a problem inside the mapping or list: said where it is
        else:
            problems.append(f"{where}: expected {self.expected()}, got {_show(value)}")

    def _json(self):
        return {"anyOf": [a.json() for a in self.alternatives]}


@dataclass
class Mapping(Type):
    """Known keys, each with its type. ``values``: the type of any other key (a map of names), else unknown
    keys are problems. ``mergeable``: a file may give part of it (``extends`` or the benchmark layer merges it
    with the rest), so the JSON Schema does not require its required keys."""
    fields: dict = field(default_factory=dict)
    required: tuple = ()
    values: Type | None = None
    min_items: int = 0
    noun: str = ""        # "a chirp" needs T
    mergeable: bool = True
    key_meaning: str = "a name"

    def expected(self):
        return "a mapping" if self.values is None else f"a mapping of {self.key_meaning}s to {self.values.expected()}"

    def check(self, value, where, problems):
        if not isinstance(value, dict) or len(value) < self.min_items:
            least = " with at least one entry" if self.min_items and isinstance(value, dict) else ""
            problems.append(f"{where}: expected {self.expected()}{least}, got {_show(value)}")
            return
        for key in self.required:
            if value.get(key) is None:
                text = f"{self.noun} needs {key}" if self.noun else "missing: this key is required"
                problems.append(f"{_join(where, key)}: {text}")
        for key, item in value.items():
            kind = self.fields.get(key, self.values)
            if item is None and key in self.fields:
                continue  # an empty key (null) is a key not given (an entry of a map of names is checked)
            if kind is None:
                problems.append(f"{_join(where, key)}: unknown key{suggest(key, self.fields)}")
            elif not isinstance(key, str):
                problems.append(f"{_join(where, key)}: expected {self.key_meaning} (a text), got {_show(key)}")
            else:
                kind.check(item, _join(where, key), problems)

    def children(self):
        return self.fields

    def _json(self):
        out: dict = {"type": "object"}
        if self.fields:  # an empty key (null) is a key not given
            out["properties"] = {k: _nullable(t.json()) for k, t in self.fields.items()}
        out["additionalProperties"] = self.values.json() if self.values is not None else False
        if self.required and not self.mergeable:
            out["required"] = list(self.required)
        if self.min_items:
            out["minProperties"] = self.min_items
        return out


@dataclass
class Tagged(Type):
    """A mapping whose ``tag`` key (e.g. an excitation's ``type``) selects its schema among ``variants``."""
    tag: str = "type"
    variants: dict = field(default_factory=dict)

    def expected(self):
        return f"a mapping with {self.tag}: {' | '.join(self.variants)}"

    def check(self, value, where, problems):
        kind = value.get(self.tag) if isinstance(value, dict) else None
        if not isinstance(kind, str) or kind not in self.variants:
            hint = suggest(kind, self.variants) if isinstance(kind, str) else ""
            problems.append(f"{where}: {self.tag} must be one of {', '.join(self.variants)}{hint}")
            return
        self.variants[kind].check(value, where, problems)

    def children(self):
        return self.variants

    def _json(self):
        # a file may override some keys of an inherited entry without repeating its tag: only a tagged entry
        # is held to its variant's keys
        return {"type": "object", "properties": {self.tag: {"enum": list(self.variants)}},
                "allOf": [{"if": {"properties": {self.tag: {"const": k}}, "required": [self.tag]}, "then": v.json()}
                          for k, v in self.variants.items()]}


def _nullable(schema: dict) -> dict:
    if isinstance(schema.get("type"), str):
        return dict(schema, type=[schema["type"], "null"])
    if "enum" in schema:
        return dict(schema, enum=schema["enum"] + [None])
    return {"anyOf": [schema, {"type": "null"}]}


def _join(where: str, key) -> str:
    return f"{where}.{key}" if where else str(key)
