"""From a sweep file to points and batches: field paths, grid and Sobol samples, hashed ids.

A *point* is one design (a base design with the varied fields set), one actuation and one model
with its options. Its ``point_id`` hashes exactly that, plus the activecath version, so a rerun
of the same sweep finds the points it already has (as signac's job ids do) and a changed sweep
gets new ids. Points go to the workers in *batches*: one design, one model, up to
``batch_size`` actuations, solved by one ``Model.solve_batch`` call. A batch is a deterministic
function of the sweep file, so a resumed run solves the same rows in the same order (and,
where a model warm-starts along a batch, gets the same numbers) as an uninterrupted one.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ... import __version__
from ...design.files import DesignError, catheter_to_toml, load_design
from ...models import get_model, model_class
from ...models.base import ModelInputError, ModelUnavailableError
from .spec import Range, SweepError, SweepSpec

__all__ = ["Batch", "Layout", "Plan", "column_name", "parse_path", "plan", "set_field"]

_SEGMENT = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+|\*)\])?")
ALL = "*"


def parse_path(text: str) -> tuple[tuple[str, int | str | None], ...]:
    """``"wires[2].routing_radius_mm"`` -> ``(("wires", 1), ("routing_radius_mm", None))``.

    List positions are 1-based in the text (as in design-file error messages) and 0-based in
    the result; ``[*]`` (every entry) is kept as ``"*"``.
    """
    parts = []
    for segment in text.split("."):
        match = _SEGMENT.fullmatch(segment)
        if match is None:
            raise ValueError("expected a design-file path like sections[1].length_mm or wires[*].routing_radius_mm")
        name, index = match.groups()
        if index is not None and index != ALL and int(index) < 1:
            raise ValueError(f"{segment}: positions are 1-based")
        parts.append((name, None if index is None else ALL if index == ALL else int(index) - 1))
    return tuple(parts)


def column_name(path: str) -> str:
    """Result column of a varied field: ``sections[1].length_mm`` -> ``sections_1_length_mm``."""
    return re.sub(r"\[(\d+)\]", r"_\1", path.replace("[*]", "_all")).replace(".", "_")


def _targets(design: dict[str, Any], path: tuple[tuple[str, Any], ...]) -> list[tuple[Any, Any]]:
    """The (container, key) pairs a path sets; ValueError says which segment is missing."""
    nodes: list[Any] = [design]
    for depth, (name, index) in enumerate(path):
        last = depth == len(path) - 1
        found: list[tuple[Any, Any]] = []
        for node in nodes:
            if not isinstance(node, dict) or name not in node:
                keys = ", ".join(node) if isinstance(node, dict) else "none"
                raise ValueError(f"no key {name!r} there (keys: {keys})")
            if index is None:
                found.append((node, name))
                continue
            items = node[name]
            if not isinstance(items, list):
                raise ValueError(f"{name} is not a list")
            if index != ALL and index >= len(items):
                raise ValueError(f"has {len(items)} {name}, no {name}[{index + 1}]")
            found += [(items, i) for i in (range(len(items)) if index == ALL else [index])]
        if last:
            return found
        nodes = [container[key] for container, key in found]
    return []


def set_field(design: dict[str, Any], path: str, value: Any) -> None:
    """Set a design-file field in place (every entry for ``[*]``)."""
    for container, key in _targets(design, parse_path(path)):
        container[key] = value


def _coerce(value: Any, like: Any) -> Any:
    """A sampled value in the type of the field it replaces (ints into float fields, Sobol into ints)."""
    if isinstance(like, bool) or isinstance(value, bool):
        return value
    if isinstance(like, int):
        return int(round(value))
    return float(value)


def _compatible(value: Any, like: Any) -> bool:
    if isinstance(like, bool):
        return isinstance(value, bool)
    if isinstance(like, int | float):
        return isinstance(value, int | float) and not isinstance(value, bool)
    return False


def samples(table: dict[str, list[Any] | Range], sampling: str, points: int | None, seed: int) -> list[dict[str, Any]]:
    """Grid (every combination, in file order) or scrambled Sobol samples (seeded) of a table."""
    keys = list(table)
    if sampling == "grid":
        return [dict(zip(keys, combo, strict=True)) for combo in itertools.product(*table.values())]
    import inspect

    from scipy.stats import qmc

    # scipy >= 1.15 names the seed ``rng``; older releases call it ``seed`` (same stream for an int)
    seeding = "rng" if "rng" in inspect.signature(qmc.Sobol).parameters else "seed"
    unit = qmc.Sobol(d=len(keys), scramble=True, **{seeding: seed}).random(points)
    ranges = [table[k] for k in keys]
    scaled = qmc.scale(unit, [r.low for r in ranges], [r.high for r in ranges])  # type: ignore[union-attr]
    return [dict(zip(keys, map(float, row), strict=True)) for row in scaled]


def _digest(obj: Any) -> str:
    text = json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False, default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:32]


@dataclass(frozen=True, slots=True)
class Layout:
    """The result columns every batch of one sweep shares (one schema for the whole dataset)."""

    parameters: dict[str, str]  # column -> design-file path
    parameter_types: dict[str, str]  # column -> "float" | "int" | "bool"
    control: str  # "tension" | "pull"
    wires: tuple[int, ...]  # actuated wire numbers, 1-based
    n_wires: int  # most wires of any base design (per-wire columns, null where absent)
    n_sections: int


@dataclass(frozen=True, slots=True)
class Batch:
    """One task: one design, one model, rows of actuations (edge units: N or mm)."""

    batch_id: str
    design: str  # the base design as the sweep file names it
    design_data: dict[str, Any]  # the design file after variation (edge units)
    parameters: dict[str, Any]  # column -> value
    model: str
    options: dict[str, Any]
    actuations: tuple[tuple[float, ...], ...]  # (B, len(layout.wires))
    point_ids: tuple[str, ...]
    tip_force_n: tuple[float, float, float]
    tip_moment_nmm: tuple[float, float, float]
    layout: Layout


@dataclass(frozen=True, slots=True)
class Plan:
    """Every batch of a sweep and what identifies it."""

    spec: SweepSpec
    batches: tuple[Batch, ...]
    layout: Layout
    sweep_id: str
    duplicates: int  # points dropped because an earlier point is the same design, actuation, model

    @property
    def expected(self) -> int:
        return sum(len(b.point_ids) for b in self.batches)


def _load_base(ref: str, index: int, base_dir: Path) -> dict[str, Any]:
    """A base design as a design-file mapping with every key written out (edge units)."""
    is_path = ref.endswith(".toml") or "/" in ref
    try:
        cat = load_design(base_dir / ref if is_path else ref)
    except DesignError as exc:
        raise SweepError(f"designs[{index + 1}] = {ref!r}: {exc}") from None
    return tomllib.loads(catheter_to_toml(cat))


def _check_models(spec: SweepSpec, bases: dict[str, dict[str, Any]]) -> None:
    from ...design.files import catheter_from_dict

    for k, entry in enumerate(spec.model_entries):
        try:
            model_class(entry.name)
        except ModelUnavailableError as exc:
            raise SweepError(f"models[{k + 1}] = {entry.name!r}: {exc}") from None
        except ValueError as exc:
            raise SweepError(f"models[{k + 1}] = {entry.name!r}: {exc}") from None
        for ref, data in bases.items():
            try:
                get_model(entry.name, catheter_from_dict(data, source=ref), **entry.options)
            except ModelInputError as exc:
                raise SweepError(f"models[{k + 1}].options: {exc}") from None


def _check_fields(spec: SweepSpec, bases: dict[str, dict[str, Any]]) -> dict[str, str]:
    """Each varied path exists in every base design and takes the given values; column types."""
    types: dict[str, str] = {}
    for path, values in (spec.vary.fields.items() if spec.vary else ()):
        where = f"vary.fields.{path}"
        try:
            parsed = parse_path(path)
        except ValueError as exc:
            raise SweepError(f"{where}: {exc}") from None
        for ref, data in bases.items():
            try:
                targets = _targets(data, parsed)
            except ValueError as exc:
                raise SweepError(f"{where}: design {ref!r} {exc}") from None
            like = targets[0][0][targets[0][1]]
            if isinstance(like, dict | list | str):
                raise SweepError(f"{where}: not a number or true/false in design {ref!r}")
            kind = "bool" if isinstance(like, bool) else "int" if isinstance(like, int) else "float"
            if isinstance(values, Range) and kind == "bool":
                raise SweepError(f"{where}: a true/false field takes a grid of values, not a range")
            for j, value in enumerate(values if isinstance(values, list) else ()):
                if not _compatible(value, like):
                    wanted = "true/false" if kind == "bool" else "a number"
                    raise SweepError(f"{where}[{j + 1}] = {value!r}: {path} is {wanted}")
                if kind == "int" and value != int(value):
                    raise SweepError(f"{where}[{j + 1}] = {value!r}: {path} is a whole number")
            types[column_name(path)] = kind
    return types


def plan(spec: SweepSpec, base_dir: str | Path = ".") -> Plan:
    """Check the sweep against its base designs and models, and cut it into batches.

    Parameters
    ----------
    spec : SweepSpec
    base_dir : path
        Folder that relative design paths in ``spec.designs`` are taken from (the sweep
        file's folder).

    Raises
    ------
    SweepError
        A base design that does not load, a field path or wire a design does not have, a value
        of the wrong kind, an unknown model or option.
    """
    base_dir = Path(base_dir)
    bases = {ref: _load_base(ref, i, base_dir) for i, ref in enumerate(spec.designs)}
    act = spec.actuation
    wires = tuple(int(w) for w in act.wires)
    for ref, data in bases.items():
        missing = [w for w in wires if w > len(data["wires"])]
        if missing:
            raise SweepError(f"actuation.wires.{missing[0]}: design {ref!r} has {len(data['wires'])} wires")
    types = _check_fields(spec, bases)
    _check_models(spec, bases)
    layout = Layout(
        parameters={column_name(p): p for p in (spec.vary.fields if spec.vary else {})},
        parameter_types=types,
        control=act.control,
        wires=wires,
        n_wires=max(len(d["wires"]) for d in bases.values()),
        n_sections=max(len(d["sections"]) for d in bases.values()),
    )
    design_samples = (samples(spec.vary.fields, spec.vary.sampling, spec.vary.points, spec.vary.seed)
                      if spec.vary else [{}])
    rows = [tuple(float(v) for v in row.values())
            for row in samples(act.wires, act.sampling, act.points, act.seed)]
    loads = {"control": act.control, "tip_force_n": [float(x) for x in act.tip_force_n],
             "tip_moment_nmm": [float(x) for x in act.tip_moment_nmm]}
    row_keys = [_digest({**loads, "wires": dict(zip(act.wires, row, strict=True))}) for row in rows]
    seen: set[str] = set()
    batches: list[Batch] = []
    for ref, base in bases.items():
        for sample in design_samples:
            design = copy.deepcopy(base)
            parameters = {}
            for path, value in sample.items():
                targets = _targets(design, parse_path(path))
                value = _coerce(value, targets[0][0][targets[0][1]])
                for container, key in targets:
                    container[key] = value
                parameters[column_name(path)] = value
            design_key = _digest(design)
            for entry in spec.model_entries:
                model_key = _digest({"model": entry.name, "options": entry.options, "activecath": __version__})
                ids = [_digest([design_key, model_key, r]) for r in row_keys]
                keep = [i for i, pid in enumerate(ids) if pid not in seen]
                seen.update(ids)
                for start in range(0, len(keep), spec.batch_size):
                    chunk = keep[start:start + spec.batch_size]
                    point_ids = tuple(ids[i] for i in chunk)
                    batches.append(Batch(
                        batch_id=_digest(point_ids),
                        design=ref,
                        design_data=design,
                        parameters=parameters,
                        model=entry.name,
                        options=dict(entry.options),
                        actuations=tuple(rows[i] for i in chunk),
                        point_ids=point_ids,
                        tip_force_n=tuple(loads["tip_force_n"]),  # type: ignore[arg-type]
                        tip_moment_nmm=tuple(loads["tip_moment_nmm"]),  # type: ignore[arg-type]
                        layout=layout,
                    ))
    total = len(bases) * len(design_samples) * len(rows) * len(spec.model_entries)
    sweep_id = _digest([b.batch_id for b in batches])
    return Plan(spec=spec, batches=tuple(batches), layout=layout, sweep_id=sweep_id,
                duplicates=total - len(seen))
