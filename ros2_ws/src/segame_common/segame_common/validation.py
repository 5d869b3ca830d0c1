"""One schema per format, one line per error: pydantic validation errors as `dotted.field: problem`.

Every boundary (site and solution files, solver options, study arguments, service requests, camera
replies) validates with a pydantic schema; this turns the first error into the message a user
reads: the field's dotted path, what is wrong, what was given, and for an unknown key the known
key it most likely meant.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import re
import typing
from typing import Any

from pydantic import BaseModel, TypeAdapter, ValidationError

_PROBLEMS = {
    "missing": "is required",
    "float_type": "must be a number",
    "float_parsing": "must be a number",
    "int_type": "must be a whole number",
    "int_from_float": "must be a whole number",
    "int_parsing": "must be a whole number",
    "bool_type": "must be true or false",
    "string_type": "must be a string",
    "finite_number": "must be a finite number",
    "dict_type": "must be a mapping",
    "model_type": "must be a mapping",
    "dataclass_type": "must be a mapping",
    "list_type": "must be a list",
    "tuple_type": "must be a list",
}


_VALIDATOR_TAG = re.compile(r"^(function|model|dataclass)-[a-z-]+\[.*\]$")  # pydantic's own loc entries
_COMPARISONS = (("greater than or equal to", ">="), ("less than or equal to", "<="), ("greater than", ">"),
                ("less than", "<"))


def _key(key: object) -> str:
    """A mapping key as a path element: plain names bare, anything else quoted."""
    text = str(key)
    return text if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", text) else repr(text[:40])


def dotted(loc: tuple) -> str:
    """('sensors', 2, 'range') -> 'sensors[2].range'."""
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def _known_keys(schema: Any, loc: tuple) -> list[str]:
    """Field names of the model or dataclass at `loc` inside `schema` ([] where it cannot be told)."""
    for part in loc:
        schema = _unwrap(schema)
        if isinstance(part, int):
            args = typing.get_args(schema)
            schema = args[0] if args else None
        else:
            hints = _field_types(schema)
            if part not in hints:
                return []
            schema = hints[part]
    return list(_field_types(_unwrap(schema)))


def _unwrap(tp: Any) -> Any:
    while typing.get_origin(tp) in (typing.Annotated, typing.Union) or type(tp).__name__ == "UnionType":
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        tp = args[0] if args else None
    return tp


def _field_types(tp: Any) -> dict[str, Any]:
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return {name: f.annotation for name, f in tp.model_fields.items()}
    if dataclasses.is_dataclass(tp):
        return typing.get_type_hints(tp, include_extras=True)
    return {}


def _shown(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def first_error(exc: ValidationError, schema: Any, prefix: str = "", show_input: bool = True) -> tuple[str, str]:
    """(dotted field, problem) of the first error of `exc`, raised validating against `schema`."""
    error = exc.errors(include_url=False)[0]
    loc = tuple(p for p in error["loc"] if not (isinstance(p, str) and _VALIDATOR_TAG.match(p)))
    field = dotted(((prefix,) if prefix else ()) + loc)
    kind = error["type"]
    if kind in ("extra_forbidden", "unexpected_keyword_argument") and loc:
        known = _known_keys(schema, loc[:-1])
        guess = difflib.get_close_matches(str(loc[-1]), known, n=1)
        field = dotted(((prefix,) if prefix else ()) + loc[:-1] + (_key(loc[-1]),))
        hint = f"did you mean {guess[0]!r}?" if guess else f"known: {', '.join(sorted(known))}"
        return field, f"is not a known key; {hint}"
    message = error["msg"].removeprefix("Value error, ")  # a schema's own check says what is wrong itself
    problem = _PROBLEMS.get(kind) or message[0].lower() + message[1:]
    problem = problem.replace("input should be", "must be")
    for words, symbol in _COMPARISONS:
        problem = problem.replace(words, symbol)
    if kind not in ("missing", "value_error") and show_input:  # a check of several keys: the input is all of them
        problem += f", got {_shown(error.get('input'))}"
    return field, problem


@functools.lru_cache(maxsize=256)
def _adapter(schema: Any) -> TypeAdapter:
    """One TypeAdapter per schema: building one compiles its validator (tens of ms for a dataclass), so a node
    validating every request, or a site read twice, builds it once."""
    return TypeAdapter(schema)


def _hashable(schema: Any) -> bool:
    try:
        hash(schema)
    except TypeError:  # e.g. Annotated around a list: no cache key, an adapter of its own
        return False
    return True


def validate(schema: Any, data: Any, prefix: str = "", error: type | None = None, show_input: bool = True) -> Any:
    """Validate `data` against a pydantic model or a dataclass; raises `error` (SchemaError or a subclass
    taking (field, problem)) naming the first bad field. Strictness is the schema's, field by field
    (numbers must be numbers, flags true or false), so containers may still be lists or tuples.
    show_input=False keeps the offending value out of the message (secrets)."""
    error = error or SchemaError
    if isinstance(schema, TypeAdapter):
        adapter = schema
    else:
        adapter = _adapter(schema) if _hashable(schema) else TypeAdapter(schema)
    target = getattr(adapter, "_type", schema)
    try:
        return adapter.validate_python(data)
    except ValidationError as exc:
        field, problem = first_error(exc, target, prefix, show_input)
        raise error(field or prefix or "input", problem) from None
    except RecursionError:
        raise error(prefix or "input", "is nested too deeply") from None


class SchemaError(ValueError):
    """Input that does not fit its schema; `field` is the dotted path of the first bad entry."""

    def __init__(self, field: str, problem: str) -> None:
        super().__init__(f"{field}: {problem}")
        self.field = field
        self.problem = problem
