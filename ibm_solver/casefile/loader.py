"""``load_case(path) -> Case``: read a TOML case file, let each section's owner validate it.

The registry maps a top-level section name to the validator of its family.  A validator takes the whole
parsed case (a dict) and returns ``{section name: validated value}`` for the sections it owns.  A family
is validated once if any of its sections is present.  A section no registered family owns is an error,
so a misspelt section never passes silently.  The built-in families are listed in ``_FAMILIES``; other
owners register themselves with :func:`register_sections`.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import hashlib
import json
import logging
from pathlib import Path
import tomllib
from types import MappingProxyType
from typing import Any, Callable, Iterable, Mapping

from ..errors import CaseError
from . import bodies, flow, model

logger = logging.getLogger(__name__)

SectionValidator = Callable[[Mapping[str, Any]], Mapping[str, Any]]

# Sections that may change between a run and its restart: they do not enter the fingerprint.
NOT_IN_FINGERPRINT = frozenset({"case", "time", "output"})

_REGISTRY: dict[str, SectionValidator] = {}


def register_sections(names: Iterable[str], validator: SectionValidator) -> None:
    """Declare that ``validator`` owns (validates) the top-level sections ``names``."""
    for name in names:
        _REGISTRY[name] = validator


def registered_sections() -> tuple[str, ...]:
    _register_builtin_families()
    return tuple(sorted(_REGISTRY))


_BUILTIN_DONE = False

# (validator, the sections it owns) of the families besides [case] and the flow-run sections
_FAMILIES = (
    (model.load_model_sections, model.SECTIONS),
    (bodies.load_body_sections, bodies.SECTIONS),
)


def _register_builtin_families() -> None:
    global _BUILTIN_DONE
    if _BUILTIN_DONE:
        return
    _BUILTIN_DONE = True
    register_sections(("case",), _validate_case_section)
    register_sections(flow.FLOW_SECTIONS, flow.load_flow_sections)
    for func, sections in _FAMILIES:
        register_sections(sections, _family_adapter(func, tuple(sections)))


def _family_adapter(func: Callable, sections: tuple[str, ...]) -> SectionValidator:
    """Wrap an owner's validator: a Mapping keyed by section names is used as is; anything else (an
    object holding all the family's sections) is stored under every present section name."""
    def validate(case):
        result = func(case)
        if isinstance(result, Mapping) and set(result) <= set(sections):
            return result
        return {s: result for s in sections if s in case}
    return validate


def _validate_case_section(case: Mapping[str, Any]) -> Mapping[str, Any]:
    return flow.load_case_section(case)


@dataclass(frozen=True)
class Case:
    """A validated case: ``sections[name]`` holds each section as its owner validated it, read-only
    (:func:`frozen`): solver objects are made from it by :func:`ibm_solver.assembly.build_solver`.

    ``raw`` is the parsed TOML, ``source`` the file path (or a label), ``fingerprint`` a SHA-256 hex
    digest of the sections that define the grid and the physics (everything but [case], [time], [output]).
    """

    sections: Mapping[str, Any]
    raw: Mapping[str, Any] = field(repr=False)
    source: str
    fingerprint: str

    @property
    def name(self) -> str:
        return self.sections["case"]["name"]

    def __getitem__(self, name: str):
        return self.sections[name]

    def __contains__(self, name: str) -> bool:
        return name in self.sections

    def get(self, name: str, default=None):
        return self.sections.get(name, default)

    @property
    def is_flow_run(self) -> bool:
        return "grid" in self.sections


def _jsonable(value, fallback):
    try:
        json.dumps(value, sort_keys=True)
        return value
    except TypeError:
        return json.loads(json.dumps(fallback, sort_keys=True, default=str))


def fingerprint(sections: Mapping[str, Any], raw: Mapping[str, Any]) -> str:
    """Hash of the physics-defining sections (validated form where JSON-serialisable, else raw)."""
    content = {name: _jsonable(value, raw.get(name)) for name, value in sections.items()
               if name not in NOT_IN_FINGERPRINT}
    text = json.dumps(content, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def case_from_dict(data: Mapping[str, Any], source: str = "<dict>") -> Case:
    """Validate an already parsed case (e.g. built in code by ``ibm-solver bench``)."""
    _register_builtin_families()
    unknown = sorted(set(data) - set(_REGISTRY))
    if unknown:
        raise CaseError(unknown[0], "unknown section; allowed sections: " + ", ".join(sorted(_REGISTRY)))
    sections: dict[str, Any] = {}
    done: set[int] = set()
    validators = [_REGISTRY["case"]] + [_REGISTRY[name] for name in data if name != "case"]
    for validator in validators:
        if id(validator) in done:
            continue
        done.add(id(validator))
        if validator is _REGISTRY["case"]:
            stem = Path(source).stem if source and not source.startswith("<") else "case"
            sections.update(flow.load_case_section(data, default_name=stem))
        else:
            sections.update(validator(data))
    return Case(sections=frozen(sections), raw=data, source=source, fingerprint=fingerprint(sections, data))


def frozen(value):
    """A read-only copy of validated data: mappings become read-only mappings, lists tuples (other
    values, frozen dataclasses included, are kept)."""
    if isinstance(value, Mapping):
        return MappingProxyType({k: frozen(v) for k, v in value.items()})
    if isinstance(value, (list, tuple)):
        return tuple(frozen(v) for v in value)
    return value


def parse_toml(text: str, source: str) -> dict:
    """Parse TOML text; a syntax error becomes a CaseError keyed by the file name (line/column in the message)."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise CaseError(Path(source).name, f"malformed TOML: {e}") from None


def load_case(path) -> Case:
    """Read, parse and validate a case file.  Every problem raises CaseError before any work is done.
    A UTF-8 byte-order mark (as some Windows editors write) is accepted."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise CaseError(str(path), "case file not found") from None
    except (OSError, UnicodeDecodeError) as e:
        raise CaseError(str(path), f"cannot read case file: {e}") from None
    return case_from_dict(parse_toml(text, str(path)), source=str(path))
