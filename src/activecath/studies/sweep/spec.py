"""The sweep file (TOML): what to vary, how to drive it, which models; validated with pydantic.

A sweep file is a contract like a design file: unknown keys are errors and every problem is
one line naming the field (1-based list positions, as in ``models[2].options``). Only the
*form* is checked here; whether a field path exists in the base designs, whether the wires
exist and whether a model accepts its options is checked by :func:`activecath.studies.sweep.points.plan`,
which has the designs at hand.

Example
-------
.. code-block:: toml

    name = "lengths"
    designs = ["two_section"]                 # built-in names or paths (relative to this file)
    models = ["constant_curvature", { name = "cosserat", options = { steps = 64 } }]
    batch_size = 32                           # points per task (one model, one design)

    [vary]                                    # design fields, by their design-file paths
    sampling = "grid"                         # every combination; or "sobol" with points, seed
    [vary.fields]
    "sections[1].length_mm" = [100.0, 200.0]
    "wires[*].routing_radius_mm" = [6.0, 8.0] # [*]: every wire gets the value

    [actuation]
    control = "tension"                       # wire tensions in N; or "pull": mm at the puller
    sampling = "grid"
    [actuation.wires]                         # wire numbers (1-based); other wires are free
    1 = [0.5, 1.0, 2.0]
"""

from __future__ import annotations

import math
import re
import tomllib
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Discriminator, Field, Tag, ValidationError, model_validator

from ...design.files import why_not  # the strict rules of design files, worded the same

__all__ = ["ActuationSpec", "ModelEntry", "Range", "SweepError", "SweepSpec", "VarySpec", "read_sweep"]

#: Most points one sweep file may describe (a guard against a typo that explodes the grid).
MAX_POINTS = 10_000_000


class SweepError(ValueError):
    """A sweep file that cannot be read or describes an impossible sweep; one line, field named."""


class _Strict(BaseModel):
    # strict, as design files (activecath.design.files): a text or a boolean is never read as a number,
    # a float never as an integer (batch_size = "26" is refused, not read as 26)
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


Finite = Annotated[float, Field(allow_inf_nan=False)]


class Range(_Strict):
    """A Sobol range ``{ low = ..., high = ... }`` (edge units of the field it varies)."""

    low: Finite
    high: Finite

    @model_validator(mode="after")
    def _ordered(self) -> Range:
        if not self.low < self.high:
            raise ValueError(f"low = {self.low:g} must be < high = {self.high:g}")
        return self


def _scalar(value: Any) -> bool | int | float:
    if not isinstance(value, bool | int | float) or (isinstance(value, float) and not math.isfinite(value)):
        raise ValueError("must be a finite number or true/false")
    return value


def _kind(value: Any) -> str:
    return "range" if isinstance(value, dict | Range) else "values"


#: A grid's list of values, or a Sobol range; tagged so that an error names one form, not both.
Sampled = Annotated[
    Annotated[Annotated[list[Annotated[Any, AfterValidator(_scalar)]], Field(min_length=1)], Tag("values")]
    | Annotated[Range, Tag("range")],
    Discriminator(_kind),
]


class _Sampled(_Strict):
    sampling: Literal["grid", "sobol"] = "grid"
    points: Annotated[int, Field(ge=1)] | None = None
    seed: Annotated[int, Field(ge=0)] = 0

    def _check_sampling(self, table: dict[str, Sampled], what: str) -> None:
        if not table:
            raise ValueError(f"{what}: give at least one entry")
        if self.sampling == "grid":
            ranges = [k for k, v in table.items() if isinstance(v, Range)]
            if ranges:
                raise ValueError(f"{what}.{ranges[0]}: grid sampling needs a list of values, not a range")
            if self.points is not None:
                raise ValueError("points: only for sampling = 'sobol' (a grid has every combination)")
            for key, values in table.items():
                if len(set(map(repr, values))) != len(values):
                    raise ValueError(f"{what}.{key}: a value is given twice")
            return
        lists = [k for k, v in table.items() if not isinstance(v, Range)]
        if lists:
            raise ValueError(f"{what}.{lists[0]}: sobol sampling needs a range {{ low = ..., high = ... }}")
        if self.points is None:
            raise ValueError("points: required for sampling = 'sobol'")
        if self.points & (self.points - 1):
            raise ValueError(
                f"points = {self.points}: Sobol points keep their balance only in powers of 2, "
                f"e.g. {1 << (self.points.bit_length() - 1)} or {1 << self.points.bit_length()}"
            )

    def count(self, table: dict[str, Sampled]) -> int:
        """How many samples this table gives."""
        if self.sampling == "sobol":
            return int(self.points or 0)
        return math.prod(len(v) for v in table.values())  # type: ignore[arg-type]


class VarySpec(_Sampled):
    """Design fields to vary, keyed by design-file path (``sections[1].length_mm``, ``wires[*]...``)."""

    fields: dict[str, Sampled]

    @model_validator(mode="after")
    def _sampled(self) -> VarySpec:
        self._check_sampling(self.fields, "fields")
        return self


class ActuationSpec(_Sampled):
    """Wire tensions (N) or pulls (mm) per wire number; wires not named are free (tension 0)."""

    control: Literal["tension", "pull"]
    wires: dict[str, Sampled]
    tip_force_n: Annotated[list[Finite], Field(min_length=3, max_length=3)] = [0.0, 0.0, 0.0]
    tip_moment_nmm: Annotated[list[Finite], Field(min_length=3, max_length=3)] = [0.0, 0.0, 0.0]

    @model_validator(mode="after")
    def _wires(self) -> ActuationSpec:
        for key, values in self.wires.items():
            if not (key.isdigit() and int(key) >= 1):
                raise ValueError(f"wires.{key}: a wire number 1, 2, ... (1-based, file order)")
            if isinstance(values, list) and any(isinstance(v, bool) for v in values):
                raise ValueError(f"wires.{key}: values must be numbers")
            low = values.low if isinstance(values, Range) else min(values)
            if self.control == "tension" and low < 0:
                raise ValueError(f"wires.{key}: tension {low:g} N < 0 (a wire cannot push)")
        self._check_sampling(self.wires, "wires")
        return self


class ModelEntry(_Strict):
    """A model by registry name with its options (as ``get_model(name, catheter, **options)``)."""

    name: Annotated[str, Field(min_length=1)]
    options: dict[str, Any] = {}


class SweepSpec(_Strict):
    """A whole sweep file."""

    name: Annotated[str, Field(min_length=1)]
    description: str = ""
    designs: Annotated[list[Annotated[str, Field(min_length=1)]], Field(min_length=1)]
    models: Annotated[
        list[Annotated[
            Annotated[Annotated[str, Field(min_length=1)], Tag("name")] | Annotated[ModelEntry, Tag("table")],
            Discriminator(lambda v: "table" if isinstance(v, dict | ModelEntry) else "name"),
        ]],
        Field(min_length=1),
    ]
    vary: VarySpec | None = None
    actuation: ActuationSpec
    batch_size: Annotated[int, Field(ge=1, le=100_000)] = 64

    @property
    def model_entries(self) -> list[ModelEntry]:
        return [ModelEntry(name=m) if isinstance(m, str) else m for m in self.models]

    @model_validator(mode="after")
    def _size(self) -> SweepSpec:
        names = [(m.name, sorted(m.options.items())) for m in self.model_entries]
        for k, entry in enumerate(names):
            if entry in names[:k]:
                raise ValueError(f"models[{k + 1}]: {entry[0]!r} with these options is listed twice")
        if len(set(self.designs)) != len(self.designs):
            raise ValueError("designs: a design is listed twice")
        designs = self.vary.count(self.vary.fields) if self.vary else 1
        total = len(self.designs) * designs * self.actuation.count(self.actuation.wires) * len(self.models)
        if total > MAX_POINTS:
            raise ValueError(f"the sweep has {total} points, more than {MAX_POINTS}; split it")
        return self


def _where(loc: tuple[Any, ...]) -> str:
    """pydantic's error location as a 1-based field path, without the union tags of :data:`Sampled`."""
    out = ""
    for i, part in enumerate(loc):
        parent = loc[i - 2] if i >= 2 else None
        if parent in ("fields", "wires") or (parent == "models" and isinstance(loc[i - 1], int)):
            continue  # the tag of the form pydantic tried ("values", "range", "name", "table")
        if isinstance(part, int):
            out += f"[{part + 1}]"
        else:
            out += ("." if out else "") + str(part)
    return out or "(file)"


def _describe(errors: list[dict[str, Any]]) -> str:
    seen: dict[str, str] = {}
    for error in errors:
        path = _where(error["loc"])
        if error["type"] == "extra_forbidden":
            text = f"{path}: unknown key (check its spelling)"
        elif error["type"] == "missing":
            text = f"{path}: required key is missing"
        elif error["type"] == "list_type" and _where(error["loc"][:-1]) == path and len(error["loc"]) > 2 \
                and error["loc"][-1] == "values":
            text = f"{path} = {error.get('input')!r}: expected a list of values (grid) or {{ low, high }} (sobol)"
        else:
            message = error["msg"].removeprefix("Value error, ")
            given = error.get("input")
            if isinstance(given, dict) and re.split(r"[.:\[ ]", message, maxsplit=1)[0] in given:
                # a rule across keys of one table: name the key it is about
                text = message if path == "(file)" else f"{path}.{message}"
            elif isinstance(given, dict | list):
                text = f"{path}: {message}"
            else:
                text = f"{path} = {given!r}: {message}{why_not(error['type'], given)}"
        seen.setdefault(path, text)  # a union gives one error per member: keep the first per field
    return "; ".join(seen.values())


def read_sweep(path: str | Path) -> tuple[SweepSpec, str]:
    """Read and validate a sweep file; returns the spec and the file's text.

    Raises
    ------
    SweepError
        Unreadable file, TOML syntax error, or invalid content (one line, the field named).
    """
    path = Path(path)
    if path.is_dir():
        raise SweepError(f"{path}: is a folder, not a sweep file")
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SweepError(f"{path}: no such sweep file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SweepError(f"{path}: cannot read: {getattr(exc, 'strerror', None) or exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SweepError(f"{path}: not valid TOML: {exc}") from None
    try:
        return SweepSpec.model_validate(data), text
    except ValidationError as exc:
        raise SweepError(f"{path}: {_describe(exc.errors())}") from None
