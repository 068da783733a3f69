"""Sweep files: many variants of one scenario, validated like scenarios.

A sweep file names a base scenario and the values to put in at key paths of
the scenario language (``bounds.speed``, ``obstacles[0].sphere.radius``)::

    scenario: ../scenarios/paper_case1_ellipse.yaml   # relative to the sweep file
    product:                                          # every combination
      discretization.degree: [[4, 4], [6, 6]]
      obstacles[0].sphere.radius: {start: 0.02, stop: 0.05, num: 4}
    zip:                                              # these vary together
      bounds.speed: [0.3, 0.35]
      bounds.angular_rate: [2.0, 2.5]
    random:                                           # reproducible draws
      count: 20
      seed: 1
      obstacles[0].sphere.center[0]: {uniform: [0.05, 0.15]}

The variants are the product of the three sets (a missing set counts as one
empty assignment).  :func:`load_sweep` reads and validates the file (one
:class:`~dsl.errors.ScenarioError` with every error at ``FILE:LINE:COLUMN``);
:func:`variants` builds every variant, each the base scenario's data with the
values put in and then validated and checked like any scenario.  A variant's
errors point at the sweep file's line that set the offending value and say
which variant it is; an invalid variant is returned as such, never dropped.

A sweep file is untrusted: its size is bounded before anything is built
(:data:`~dsl.limits.MAX_SWEEP_VARIANTS`, counted without making a variant),
and the variants' names, which become folder names, must each be one safe
path component (:func:`safe_component`); either fault is one error at the
sweep file's line.
"""

from __future__ import annotations

import copy
import itertools
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any

import numpy as np
from pydantic import Discriminator, Field, Tag, ValidationError, field_validator, model_validator

from rodplan.dsl.check import check
from rodplan.dsl.errors import (
    KEY_PATH,
    Diagnostic,
    KeyPath,
    ScenarioError,
    format_path,
    parse_key_path,
    sort_diagnostics,
)
from rodplan.dsl.limits import MAX_NAME_LENGTH, MAX_SWEEP_VARIANTS
from rodplan.dsl.loader import read_mapping, read_scenario_data, read_text, translate, validate_data
from rodplan.dsl.models import Model, Scenario, is_sheet_data
from rodplan.dsl.types import Integer, Number, Text, describe, rule
from rodplan.dsl.yaml_source import SourceEntry, SourceMap

RESERVED = ("count", "seed")
"""Keys of ``random`` that are not key paths."""
SAFE_COMPONENT = re.compile(r"[A-Za-z0-9_.-]+")
"""The characters of a name that becomes a folder or file name (one path component)."""


def component_rule(length: int = MAX_NAME_LENGTH) -> str:
    """What :func:`safe_component` accepts, as messages say it."""
    return f"letters, digits, '_', '.' and '-', not starting with '.', at most {length} characters"


def safe_component(text: str) -> bool:
    """Whether ``text`` can name a folder inside an output folder: one path component of
    ASCII letters, digits, ``_``, ``.`` and ``-``, not starting with a dot (so neither
    ``..`` nor a hidden name), at most :data:`~dsl.limits.MAX_NAME_LENGTH` characters."""
    return (isinstance(text, str) and 0 < len(text) <= MAX_NAME_LENGTH
            and SAFE_COMPONENT.fullmatch(text) is not None and not text.startswith("."))


class Linspace(Model):
    """``num`` equally spaced values from ``start`` to ``stop`` (both included)."""

    start: Number
    stop: Number
    num: Annotated[Integer, Field(ge=1, le=MAX_SWEEP_VARIANTS)]

    def values(self) -> list[float]:
        return [float(value) for value in np.linspace(self.start, self.stop, self.num)]


class Uniform(Model):
    """A draw uniform on ``[low, high]``."""

    uniform: Annotated[tuple[Number, Number], Field()]

    @field_validator("uniform")
    @classmethod
    def _ordered(cls, value: tuple[float, float]) -> tuple[float, float]:
        if value[0] > value[1]:
            raise rule("the interval is empty", found=describe(list(value)),
                       expected="[low, high] with low <= high")
        return value


class Choice(Model):
    """A draw among ``choice`` (each equally likely)."""

    choice: Annotated[list[Any], Field(min_length=1)]


def _draw_kind(value: Any) -> str:
    return "choice-draw" if isinstance(value, dict) and "choice" in value else "uniform-draw"


def _values_kind(value: Any) -> str:
    return "range-values" if isinstance(value, dict) else "list-values"


Draw = Annotated[Annotated[Uniform, Tag("uniform-draw")] | Annotated[Choice, Tag("choice-draw")],
                 Discriminator(_draw_kind)]
"""A random draw: ``{uniform: [low, high]}`` or ``{choice: [...]}``."""
Values = Annotated[Annotated[list[Any], Tag("list-values")]
                   | Annotated[Linspace, Tag("range-values")], Discriminator(_values_kind)]
"""The values of a product key: a list, or ``{start, stop, num}``."""
TAGS = {"uniform-draw", "choice-draw", "list-values", "range-values", "draws"}
"""Parts of pydantic's error locations that are not keys of the file."""
ALLOWED = {"product": ["start", "stop", "num"], "random": ["uniform", "choice"]}


def _key(path: str) -> None:
    if not KEY_PATH.match(path):
        raise rule("not a key path", [path], found=repr(path),
                   expected="names joined by '.', with [i] for list items, as in "
                            "'obstacles[0].sphere.radius'")


class Random(Model):
    """``count`` reproducible draws (``seed``) of the values under the other keys."""

    count: Annotated[Integer, Field(ge=1, le=MAX_SWEEP_VARIANTS)]
    seed: Integer = 0
    draws: dict[str, Draw] = Field(default_factory=dict)

    @model_validator(mode="before")
    @classmethod
    def _split(cls, data: Any) -> Any:
        if not isinstance(data, dict):
            return data
        draws = {key: value for key, value in data.items() if key not in RESERVED}
        for key in draws:
            _key(key)
        return {**{key: data[key] for key in RESERVED if key in data}, "draws": draws}


class Sweep(Model):
    """A sweep file: the base scenario and the values to vary."""

    scenario: Text
    name: Text | None = None
    product: dict[str, Values] = Field(default_factory=dict)
    zip: dict[str, Annotated[list[Any], Field(min_length=1)]] = Field(default_factory=dict)
    random: Random | None = None

    @field_validator("product", "zip")
    @classmethod
    def _keys(cls, value: dict[str, Any]) -> dict[str, Any]:
        for key, values in value.items():
            _key(key)
            if isinstance(values, list) and not values:
                raise rule("no values", [key], expected="at least one value")
        return value

    @model_validator(mode="after")
    def _consistent(self) -> Sweep:
        lengths = {key: len(values) for key, values in self.zip.items()}
        if len(set(lengths.values())) > 1:
            first = next(iter(lengths))
            for key, length in lengths.items():
                if length != lengths[first]:
                    raise rule("zip lists must have equal lengths", ["zip", key],
                               found=f"{length} values",
                               expected=f"{lengths[first]}, as {first}")
        seen: dict[str, str] = {}
        for section, keys in (("product", self.product), ("zip", self.zip),
                              ("random", self.random.draws if self.random else {})):
            for key in keys:
                if key in seen:
                    raise rule(f"set twice, in {seen[key]} and in {section}", [section, key])
                seen[key] = section
        return self

    def sizes(self) -> dict[str, int]:
        """The number of assignments of each set (``product``, ``zip``, ``random``), counted
        without making them; the sweep has their product of variants."""
        product = 1
        for values in self.product.values():
            product *= values.num if isinstance(values, Linspace) else len(values)
        return {"product": product,
                "zip": len(next(iter(self.zip.values()))) if self.zip else 1,
                "random": self.random.count if self.random is not None else 1}

    def count(self) -> int:
        """The number of variants (:meth:`sizes` multiplied), without making them."""
        return math.prod(self.sizes().values())

    def axes(self) -> list[list[dict[str, Any]]]:
        """The three sets of assignments (product, zip, random), each a list of
        ``{key path: value}``."""
        product_keys = list(self.product)
        product_values = [values.values() if isinstance(values, Linspace) else values
                          for values in self.product.values()]
        product = [dict(zip(product_keys, combination, strict=True))
                   for combination in itertools.product(*product_values)]
        zipped = [dict(zip(self.zip, items, strict=True))
                  for items in zip(*self.zip.values(), strict=True)] or [{}]
        drawn: list[dict[str, Any]] = [{}]
        if self.random is not None:
            generator = np.random.default_rng(self.random.seed)
            drawn = []
            for _ in range(self.random.count):
                values = {}
                for key, draw in self.random.draws.items():
                    if isinstance(draw, Uniform):
                        values[key] = float(generator.uniform(*draw.uniform))
                    else:
                        values[key] = draw.choice[int(generator.integers(len(draw.choice)))]
                drawn.append(values)
        return [product, zipped, drawn]


@dataclass(frozen=True)
class Variant:
    """One variant: its index and name, the values put in, and the scenario (or its errors)."""

    index: int
    name: str
    values: dict[str, Any]
    scenario: Scenario | None
    diagnostics: tuple[Diagnostic, ...] = field(default=())

    @property
    def valid(self) -> bool:
        return self.scenario is not None


@dataclass(frozen=True)
class LoadedSweep:
    """A validated sweep file, its source map, and the base scenario's data and source."""

    sweep: Sweep
    source: SourceMap
    base_data: dict[str, Any]
    base_source: SourceMap


SWEEP_KEYS = ("product", "zip", "random")
"""The keys that make a file with ``scenario`` a sweep file."""


def is_sweep_file(path: str | Path) -> bool:
    """Whether ``path`` holds a sweep (a mapping with ``scenario`` and ``product``, ``zip``
    or ``random``) rather than a scenario; a file that cannot be read is not one (the
    scenario loader then says why)."""
    try:
        data = read_mapping(read_text(path), str(path), "a mapping").data
    except ScenarioError:
        return False
    return isinstance(data, dict) and "scenario" in data and any(key in data
                                                                 for key in SWEEP_KEYS)


def load_sweep(path: str | Path) -> LoadedSweep:
    """Read and validate a sweep file and read its base scenario's YAML.

    Raises
    ------
    ScenarioError
        Every error of the sweep file, at ``FILE:LINE:COLUMN`` (or the base
        scenario's YAML errors).
    """
    name = str(path)
    loaded = read_mapping(read_text(path), name, "a mapping with 'scenario' and 'product', "
                                                 "'zip' or 'random'")
    diagnostics = list(loaded.errors)
    try:
        sweep = Sweep.model_validate(loaded.data)
    except ValidationError as error:
        for item in error.errors(include_url=False):
            diagnostic = translate(item, loaded.source, loaded.data)
            diagnostics.append(_sweep_diagnostic(diagnostic, item, loaded))
        raise ScenarioError(sort_diagnostics(diagnostics)) from None
    if diagnostics:
        raise ScenarioError(sort_diagnostics(diagnostics))
    _check_size(sweep, loaded.source)
    base = Path(sweep.scenario)
    if not base.is_absolute():
        base = Path(path).parent / base
    base_name = str(base)
    if base.suffix.lower() not in (".yaml", ".yml"):  # a sweep names scenario files only
        where = loaded.source.position(("scenario",))
        raise ScenarioError([Diagnostic(
            "error", "the base scenario must be a YAML file", ("scenario",), where.file,
            where.line, where.column, found=repr(sweep.scenario),
            expected="a path ending in .yaml or .yml")])
    try:
        base_text = read_text(base)
    except ScenarioError as error:
        where = loaded.source.position(("scenario",))
        raise ScenarioError([Diagnostic(
            "error", f"the base scenario {base_name}: {error.diagnostics[0].message}",
            ("scenario",), where.file, where.line, where.column)]) from None
    # the scenario loader's own reading: its errors are at the base file's lines
    base_loaded = read_scenario_data(base_text, base_name)
    if base_loaded.errors:  # duplicate keys, unsafe tags: what `rodplan check` reports
        raise ScenarioError(sort_diagnostics(base_loaded.errors))
    if is_sheet_data(base_loaded.data):  # sweeps plan rods: a sheet's variants would fail
        where = loaded.source.position(("scenario",))
        raise ScenarioError([Diagnostic(
            "error", "a sweep's base scenario must be a rod's: sweeps of sheets are not "
            "supported yet", ("scenario",), where.file, where.line, where.column,
            found=f"{base_name}, a sheet (formation.sheet)",
            expected="a rod's scenario (solve a sheet with rodplan solve)")])
    result = LoadedSweep(sweep, loaded.source, base_loaded.data, base_loaded.source)
    _fit_default_name(result)
    _check_names(result)
    return result


def _fit_default_name(loaded: LoadedSweep) -> None:
    """A base without ``name`` is named after its file (:func:`dsl.loader.default_name`, a
    safe name); cut it so that its variants' names fit :data:`~dsl.limits.MAX_NAME_LENGTH`
    (the index that follows keeps them apart).  A name the file gives is never changed."""
    name = loaded.base_data.get("name")
    if loaded.base_source.entry(("name",)) is None and isinstance(name, str):
        loaded.base_data["name"] = name[:MAX_NAME_LENGTH - len(variant_name("", 0))]


def _check_size(sweep: Sweep, source: SourceMap) -> None:
    """Refuse a sweep of more than :data:`~dsl.limits.MAX_SWEEP_VARIANTS` variants, at the
    key of its largest set, before a single variant is made."""
    count = sweep.count()
    if count <= MAX_SWEEP_VARIANTS:
        return
    sizes = sweep.sizes()
    largest = max((key for key in sizes if getattr(sweep, key)), key=lambda key: sizes[key])
    where = source.position((largest,), key=True)
    factors = ", ".join(f"{key} {size}" for key, size in sizes.items())
    raise ScenarioError([Diagnostic(
        "error", f"the sweep has {count} variants, more than the limit of "
                 f"{MAX_SWEEP_VARIANTS}", (largest,), where.file, where.line, where.column,
        found=factors, expected=f"at most {MAX_SWEEP_VARIANTS} variants in all")])


def _check_names(loaded: LoadedSweep) -> None:
    """Refuse a base scenario whose ``name`` cannot name the variants' folders (``..``, a
    slash, a hidden name, too long), at the sweep file's ``scenario`` key."""
    name = loaded.base_data.get("name")
    if isinstance(name, str) and safe_component(variant_name(name, 0)):
        return
    where = loaded.source.position(("scenario",))
    written = loaded.base_source.entry(("name",))
    origin = (f"written at {written.value.file}:{written.value.line}:{written.value.column}"
              if written is not None else "made from the file name")  # kept safe: defensive
    found = repr(name) if isinstance(name, str) else describe(name)
    if isinstance(name, str) and len(found) > 60:
        found = f"{found[:57]}... ({len(name)} characters)"
    longest = MAX_NAME_LENGTH - len(variant_name("", 0))
    raise ScenarioError([Diagnostic(
        "error", f"the base scenario's name ({origin}) cannot name the variants' folders",
        ("scenario",), where.file, where.line, where.column, found=found,
        expected=f"{component_rule(longest)}, as each variant adds '-NNNN'")])


def _sweep_diagnostic(diagnostic: Diagnostic, item: dict[str, Any], loaded) -> Diagnostic:
    """Place an error of the sweep models by the keys of the file (pydantic's locations
    hold union tags), and name the keys an unknown key could have been."""
    path = tuple(part for part in diagnostic.path if part not in TAGS)
    expected, suggestion = diagnostic.expected, diagnostic.suggestion
    if diagnostic.message == "unknown key":
        if len(path) == 1:
            allowed = ["scenario", "name", "product", "zip", "random"]
        else:
            allowed = ALLOWED.get(str(path[0]), [])
        expected = "one of " + ", ".join(f"'{key}'" for key in allowed) if allowed else None
        suggestion = _closest(str(path[-1]), allowed) if allowed else None
    position = loaded.source.position(path, key=diagnostic.message == "unknown key") \
        if diagnostic.message != "required key is missing" else \
        loaded.source.position(path[:-1], key=True)
    return Diagnostic("error", diagnostic.message, path, position.file, position.line,
                      position.column, found=diagnostic.found, expected=expected,
                      suggestion=suggestion)


def _closest(word: str, choices: list[str]) -> str | None:
    from rodplan.dsl.types import closest

    return closest(word, choices)


def _put(data: Any, path: KeyPath, value: Any, key: str) -> None:
    """Set ``data[path] = value``, creating missing mappings; a missing list item is an
    error (the sweep cannot guess the rest of it)."""
    node = data
    for depth, part in enumerate(path):
        last = depth == len(path) - 1
        if isinstance(part, int):
            if not isinstance(node, list) or part >= len(node):
                size = len(node) if isinstance(node, list) else 0
                raise KeyError(f"{format_path(path[:depth])} has {size} items, so there is "
                               f"no [{part}] to set {key}")
            if last:
                node[part] = copy.deepcopy(value)
            else:
                node = node[part]
            continue
        if not isinstance(node, dict):
            raise KeyError(f"{format_path(path[:depth]) or 'the scenario'} is not a mapping, "
                           f"so {key} cannot be set")
        if last:
            node[part] = copy.deepcopy(value)
        else:
            node = node.setdefault(part, {})


def _section(sweep: Sweep, key: str) -> str:
    if key in sweep.product:
        return "product"
    if key in sweep.zip:
        return "zip"
    return "random"


def _variant_source(loaded: LoadedSweep, values: dict[str, Any]) -> SourceMap:
    """The base scenario's source map, with each swept path (and everything under it)
    placed at the sweep file's line that sets it."""
    entries = dict(loaded.base_source.entries)
    for key in values:
        path = parse_key_path(key)
        for known in [known for known in entries if known[:len(path)] == path]:
            del entries[known]
        section = _section(loaded.sweep, key)
        where = loaded.source.entry((section, key))
        if where is not None:
            entries[path] = SourceEntry(value=where.key or where.value, key=where.key)
    return SourceMap(loaded.base_source.file, entries)


def _values_text(values: dict[str, Any], limit: int = 80) -> str:
    text = ", ".join(f"{key}={value}" for key, value in values.items())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def variant_name(base: str, index: int) -> str:
    """The name of variant ``index``: the base scenario's name and a zero-padded number
    (four digits: a sweep has at most :data:`~dsl.limits.MAX_SWEEP_VARIANTS` variants)."""
    return f"{base}-{index:04d}"


def variants(loaded: LoadedSweep) -> list[Variant]:
    """Every variant of the sweep, in order, each validated and checked like a scenario."""
    base_name = str(loaded.base_data["name"])
    out = []
    combinations = itertools.product(*loaded.sweep.axes())
    for index, parts in enumerate(combinations):
        values = {key: value for part in parts for key, value in part.items()}
        name = variant_name(base_name, index)
        data = copy.deepcopy(loaded.base_data)
        data["name"] = name
        label = f"in variant {index} ({_values_text(values)})"
        key = ""
        try:
            for key, value in values.items():
                _put(data, parse_key_path(key), value, key)
        except KeyError as error:
            section = _section(loaded.sweep, key)
            where = loaded.source.position((section, key), key=True)
            out.append(Variant(index, name, values, None, (Diagnostic(
                "error", f"{label}: {error.args[0]}", (section, key), where.file, where.line,
                where.column),)))
            continue
        source = _variant_source(loaded, values)
        try:
            scenario = validate_data(data, source)
        except ScenarioError as error:
            out.append(Variant(index, name, values, None,
                               tuple(_labelled(item, label) for item in error.diagnostics)))
            continue
        found = [item for item in check(scenario) if item.is_error]
        if found:
            out.append(Variant(index, name, values, None,
                               tuple(_labelled(item, label) for item in found)))
            continue
        out.append(Variant(index, name, values, scenario))
    return out


def _labelled(diagnostic: Diagnostic, label: str) -> Diagnostic:
    return Diagnostic(diagnostic.severity, f"{label}: {diagnostic.message}", diagnostic.path,
                      diagnostic.file, diagnostic.line, diagnostic.column,
                      found=diagnostic.found, expected=diagnostic.expected,
                      suggestion=diagnostic.suggestion)
