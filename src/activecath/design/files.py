"""Design files (TOML, edge units) to and from :class:`~activecath.design.Catheter` (SI).

The file format is a contract: tools outside this repository write these files. Lengths are in
mm, angles in degrees, the backbone modulus in GPa and the wire modulus in MPa; every key
carries its unit. Unknown keys are errors so that a typo is never silently ignored. Validation
(pydantic) lives here and only here; errors name the file, the field (1-based, as in
``wires[2].routing_radius_mm``), the value and what is allowed, in one line.

Strict values
-------------
A number is a TOML integer or float, nothing else: ``disk_count = true`` (a boolean) and
``length_mm = "25"`` (text) are refused, not converted; an integer key (``disk_count``,
``section``) refuses ``4.0``. Wire angles lie in [-360, 360] degrees.

Wire holes
----------
Every wire enters the base plate and runs through the disks of section 1 (and on to its own
section), so every two wires share disks. Two wires whose holes would overlap are refused,
naming both. A hole is taken to be as wide as its wire (``diameter_mm``): the design file gives
no other size, a hole is at least that wide, and a clearance would be a guess. Two holes
overlap when their centres, ``routing_radius_mm`` at ``angle_deg`` in the disk plane, are closer
than the mean of the two wires' diameters (for equal wires: closer than one hole diameter);
wires without a ``diameter_mm`` are lines, and their holes are refused only where they
coincide (centres less than 1 um apart: ``angle_deg = 0`` and ``360`` is the same hole).

Recordings (optional)
---------------------
``wires[i].series_compliance_mm_per_n`` adds a compliance in series with the wire (a drive
train, a sheath; ``Catheter.wire_compliances``); ``wires[i].zero_offset_mm`` is the recorded pull
at which the wire is just straight (replays give the models ``pull - zero_offset``); the
``[tracker]`` table (``rotation_vector_deg``, ``translation_mm``, ``marker_offset_mm``,
``latency_s``, ``gravity_m_per_s2``) says where and when a position tracker sees the tip
(:class:`~activecath.design.Tracker`; a row measured at ``t`` responds to the recorded commands
at ``t + latency_s``). ``activecath calibrate``
fits them and writes them here.

Limits (optional)
-----------------
``backbone.elastic_strain_limit_percent``, ``wires[i].elastic_strain_limit_percent`` and
``wires[i].max_tension_n`` give the materials' limits: a solve that strains a material past
its elastic limit carries a warning, one that needs more than a wire's ``max_tension_n`` (its
breaking load) is not a possible answer and is flagged not converged (``models/_gate.py``).
"""

from __future__ import annotations

import json
import math
import os
import tomllib
from importlib import resources
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import tomli_w
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from .catheter import Backbone, Catheter, Material, Section, Tracker, Wire
from .fileio import write_text_atomic
from .units import DEG, GPA, MM, MPA

__all__ = [
    "DEFAULT_DESIGN",
    "DesignError",
    "catheter_from_dict",
    "catheter_to_toml",
    "design_names",
    "load_design",
]

DEFAULT_DESIGN = "liu2020"

Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegative = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Percent = Annotated[float, Field(gt=0, le=100, allow_inf_nan=False)]

#: Hole centres closer than this (m) are the same hole, whatever the wires' diameters.
_SAME_HOLE = 1e-6


class DesignError(ValueError):
    """A design file that cannot be read or describes an impossible catheter."""


class _Strict(BaseModel):
    # strict: a boolean or a text is never read as a number, a float never as an integer.
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


class BackboneSpec(_Strict):
    outer_diameter_mm: Positive
    inner_diameter_mm: NonNegative = 0.0
    youngs_modulus_gpa: Positive
    poisson_ratio: Annotated[float, Field(gt=-1.0, le=0.5)] | None = None
    shear_modulus_gpa: Positive | None = None
    density_kg_m3: Positive | None = None
    elastic_strain_limit_percent: Percent | None = None

    @model_validator(mode="after")
    def _one_shear_law(self) -> BackboneSpec:
        if self.inner_diameter_mm >= self.outer_diameter_mm:
            raise ValueError(
                f"inner_diameter_mm = {self.inner_diameter_mm:g} must be < outer_diameter_mm "
                f"= {self.outer_diameter_mm:g}"
            )
        if self.poisson_ratio is not None and self.shear_modulus_gpa is not None:
            raise ValueError("give poisson_ratio or shear_modulus_gpa, not both")
        return self


class SectionSpec(_Strict):
    length_mm: Positive
    disk_count: Annotated[int, Field(ge=1, le=10_000)]
    disk_thickness_mm: NonNegative = 0.0
    disk_diameter_mm: Positive
    disk_density_kg_m3: Positive | None = None


class WireSpec(_Strict):
    section: Annotated[int, Field(ge=1)]
    angle_deg: Annotated[float, Field(ge=-360.0, le=360.0, allow_inf_nan=False)]
    routing_radius_mm: Positive
    diameter_mm: Positive | None = None
    youngs_modulus_mpa: Positive | None = None
    free_length_mm: NonNegative = 0.0
    guided: bool = True
    friction_coefficient: Annotated[float, Field(ge=0, le=10, allow_inf_nan=False)] = 0.0
    max_tension_n: Positive | None = None
    elastic_strain_limit_percent: Percent | None = None
    series_compliance_mm_per_n: Annotated[float, Field(ge=0, le=1000, allow_inf_nan=False)] = 0.0
    zero_offset_mm: Annotated[float, Field(ge=-1000, le=1000, allow_inf_nan=False)] = 0.0

    @model_validator(mode="after")
    def _modulus_needs_diameter(self) -> WireSpec:
        if self.youngs_modulus_mpa is not None and self.diameter_mm is None:
            raise ValueError("youngs_modulus_mpa needs diameter_mm (the wire's cross-section)")
        return self


Coordinate = Annotated[float, Field(ge=-1e6, le=1e6, allow_inf_nan=False)]


class TrackerSpec(_Strict):
    # base -> tracker: p_tracker = R(rotation_vector) p_base + translation (see design.Tracker)
    rotation_vector_deg: Annotated[list[Annotated[float, Field(ge=-360, le=360, allow_inf_nan=False)]],
                                   Field(min_length=3, max_length=3)] = [0.0, 0.0, 0.0]
    translation_mm: Annotated[list[Coordinate], Field(min_length=3, max_length=3)] = [0.0, 0.0, 0.0]
    marker_offset_mm: Annotated[float, Field(ge=-1000, le=1000, allow_inf_nan=False)] = 0.0
    # a row measured at t responds to the recording's commands at t + latency_s (design.Tracker)
    latency_s: Annotated[float, Field(ge=-60, le=60, allow_inf_nan=False)] = 0.0
    # gravitational acceleration in the tracker's frame (design.Tracker.gravity); absent = none
    gravity_m_per_s2: Annotated[list[Annotated[float, Field(ge=-100, le=100, allow_inf_nan=False)]],
                                Field(min_length=3, max_length=3)] | None = None


class DesignSpec(_Strict):
    name: Annotated[str, Field(min_length=1)]
    description: str = ""
    backbone: BackboneSpec
    sections: Annotated[list[SectionSpec], Field(min_length=1)]
    wires: Annotated[list[WireSpec], Field(min_length=1)]
    tracker: TrackerSpec | None = None


def _field_path(loc: tuple[Any, ...]) -> str:
    """``('wires', 1, 'routing_radius_mm')`` -> ``wires[2].routing_radius_mm`` (1-based)."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part + 1}]"
        else:
            out += ("." if out else "") + str(part)
    return out or "(file)"


def _toml_text(value: Any) -> str:
    """A value as it reads in the file (``true``, ``"25"``, ``4.5``)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, float) and not math.isfinite(value):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list):
        return "a list"
    return repr(value)


def _schema_of(loc: tuple[Any, ...]) -> dict[str, Any]:
    """The JSON-schema entry of the field at ``loc`` (its type and bounds), {} if none."""
    schema = DesignSpec.model_json_schema()
    defs = schema.get("$defs", {})
    node: dict[str, Any] = schema
    for part in loc:
        if "$ref" in node:
            node = defs[node["$ref"].rsplit("/", 1)[-1]]
        if isinstance(part, int):
            node = node.get("items", {})
        else:
            node = node.get("properties", {}).get(part, {})
        if "$ref" in node:
            node = defs[node["$ref"].rsplit("/", 1)[-1]]
    options = [o for o in node.get("anyOf", [node]) if o.get("type") != "null"]
    return options[0] if options else node


def _fmt_bound(value: float) -> str:
    return f"{value:g}"


def _allowed(loc: tuple[Any, ...]) -> str:
    """What the field at ``loc`` accepts, in words: ``an integer in [1, 10000]``."""
    entry = _schema_of(loc)
    kind = entry.get("type")
    if kind == "boolean":
        return "true or false"
    if kind == "string":
        return "text in quotes"
    if kind == "array":
        return "a list of tables ([[...]] entries)"
    if kind == "object" or "properties" in entry:
        return "a table"
    noun = {"integer": "an integer", "number": "a number"}.get(kind or "", "a value")
    lo, lo_open = entry.get("minimum"), False
    if "exclusiveMinimum" in entry:
        lo, lo_open = entry["exclusiveMinimum"], True
    hi, hi_open = entry.get("maximum"), False
    if "exclusiveMaximum" in entry:
        hi, hi_open = entry["exclusiveMaximum"], True
    if lo is not None and hi is not None:
        return f"{noun} in {'(' if lo_open else '['}{_fmt_bound(lo)}, {_fmt_bound(hi)}{')' if hi_open else ']'}"
    if lo is not None:
        return f"{noun} {'>' if lo_open else '>='} {_fmt_bound(lo)}"
    if hi is not None:
        return f"{noun} {'<' if hi_open else '<='} {_fmt_bound(hi)}"
    return noun


def why_not(kind: str, given: Any) -> str:
    """Why a value of the wrong type was refused (the strict rules of the module docstring)."""
    if isinstance(given, bool) and kind in ("float_type", "int_type"):
        return " (a boolean is not a number)"
    if isinstance(given, str) and kind in ("float_type", "int_type"):
        return f" (text is not a number: write {given.strip()} without quotes)" if _is_number(given) \
            else " (text is not a number)"
    if isinstance(given, float) and kind == "int_type":
        return " (write it without a decimal point)"
    if isinstance(given, str) and kind == "bool_type":
        return f" (write {given.strip().lower()} without quotes)" if given.strip().lower() in ("true", "false") \
            else ""
    return ""


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _describe(error: dict[str, Any]) -> str:
    """One problem in one phrase: the 1-based field, the value as written, what is allowed."""
    loc = tuple(error["loc"])
    path = _field_path(loc)
    kind = error["type"]
    if kind == "extra_forbidden":
        return f"{path}: unknown key (check its spelling and unit suffix)"
    if kind == "missing":
        return f"{path}: required key is missing ({_allowed(loc)})"
    given = error.get("input")
    if isinstance(given, dict) and kind.startswith("value_error"):
        # A rule across keys of one table: name the key it is about.
        message = error["msg"].removeprefix("Value error, ")
        first = message.split(" ", 1)[0]
        return f"{path}.{message}" if first in given else f"{path}: {message}"
    if kind.startswith("value_error"):
        return f"{path} = {_toml_text(given)}: {error['msg'].removeprefix('Value error, ')}"
    return f"{path} = {_toml_text(given)}: must be {_allowed(loc)}{why_not(kind, given)}"


def _hole_clashes(spec: DesignSpec) -> list[str]:
    """Pairs of wires whose holes overlap (see "Wire holes" in the module docstring)."""
    problems = []
    wires = spec.wires
    centres = [(w.routing_radius_mm * math.cos(math.radians(w.angle_deg)),
                w.routing_radius_mm * math.sin(math.radians(w.angle_deg))) for w in wires]
    for i in range(len(wires)):
        for j in range(i + 1, len(wires)):
            a, b = wires[i], wires[j]
            gap_mm = math.dist(centres[i], centres[j])
            need_mm = 0.5 * ((a.diameter_mm or 0.0) + (b.diameter_mm or 0.0))
            if gap_mm * MM >= max(need_mm * MM, _SAME_HOLE):
                continue
            shared = min(a.section, b.section)
            where = "section 1" if shared == 1 else f"sections 1..{shared}"
            rule = (f"at least {need_mm:g} mm apart (the mean of their diameters)" if need_mm * MM > _SAME_HOLE
                    else "in different places (wires without diameter_mm need distinct holes)")
            problems.append(
                f"wires[{i + 1}] (angle_deg = {a.angle_deg:g}, routing_radius_mm = {a.routing_radius_mm:g}) and "
                f"wires[{j + 1}] (angle_deg = {b.angle_deg:g}, routing_radius_mm = {b.routing_radius_mm:g}) "
                f"share the disks of {where} and their holes are {gap_mm:.4g} mm apart: hole centres must be "
                + rule
            )
    return problems


def catheter_from_dict(data: dict[str, Any], *, source: str = "<dict>") -> Catheter:
    """Validate a design mapping (edge units) and build the SI :class:`Catheter`.

    Raises
    ------
    DesignError
        One line, starting with ``source``; every problem names the field (1-based), the
        value as written and what is allowed.
    """
    try:
        spec = DesignSpec.model_validate(data)
    except ValidationError as exc:
        problems = "; ".join(_describe(e) for e in exc.errors())
        raise DesignError(f"{source}: {problems}") from None
    clashes = _hole_clashes(spec)
    if clashes:
        raise DesignError(f"{source}: " + "; ".join(clashes))
    b = spec.backbone
    material = Material(
        youngs_modulus=b.youngs_modulus_gpa * GPA,
        poisson_ratio=0.3 if b.poisson_ratio is None else b.poisson_ratio,
        shear_modulus=None if b.shear_modulus_gpa is None else b.shear_modulus_gpa * GPA,
        density=b.density_kg_m3,
        elastic_strain_limit=_fraction(b.elastic_strain_limit_percent),
    )
    try:
        return Catheter(
            name=spec.name,
            description=spec.description,
            backbone=Backbone(
                outer_diameter=b.outer_diameter_mm * MM,
                inner_diameter=b.inner_diameter_mm * MM,
                material=material,
            ),
            sections=tuple(
                Section(
                    length=s.length_mm * MM,
                    disk_count=s.disk_count,
                    disk_thickness=s.disk_thickness_mm * MM,
                    disk_diameter=s.disk_diameter_mm * MM,
                    disk_density=s.disk_density_kg_m3,
                )
                for s in spec.sections
            ),
            wires=tuple(
                Wire(
                    section=w.section - 1,
                    angle=w.angle_deg * DEG,
                    routing_radius=w.routing_radius_mm * MM,
                    diameter=None if w.diameter_mm is None else w.diameter_mm * MM,
                    youngs_modulus=None if w.youngs_modulus_mpa is None else w.youngs_modulus_mpa * MPA,
                    free_length=w.free_length_mm * MM,
                    guided=w.guided,
                    friction_coefficient=w.friction_coefficient,
                    max_tension=w.max_tension_n,
                    elastic_strain_limit=_fraction(w.elastic_strain_limit_percent),
                    series_compliance=w.series_compliance_mm_per_n * MM,
                    zero_offset=w.zero_offset_mm * MM,
                )
                for w in spec.wires
            ),
            tracker=None if spec.tracker is None else _tracker(spec.tracker),
            source=source,
        )
    except ValueError as exc:
        raise DesignError(f"{source}: {exc}") from None


def _tracker(spec: TrackerSpec) -> Tracker:
    from scipy.spatial.transform import Rotation

    rotation = Rotation.from_rotvec(np.array(spec.rotation_vector_deg) * DEG).as_matrix()
    return Tracker(rotation=rotation, translation=np.array(spec.translation_mm) * MM,
                   marker_offset=spec.marker_offset_mm * MM, latency=spec.latency_s,
                   gravity=None if spec.gravity_m_per_s2 is None else np.array(spec.gravity_m_per_s2))


def _tracker_dict(tracker: Tracker) -> dict[str, Any]:
    from scipy.spatial.transform import Rotation

    rotvec = Rotation.from_matrix(tracker.rotation).as_rotvec() / DEG
    return {"rotation_vector_deg": [_edge(v) for v in rotvec],
            "translation_mm": [_edge(v / MM) for v in tracker.translation],
            "marker_offset_mm": _edge(tracker.marker_offset / MM)} | (
                {"latency_s": _edge(tracker.latency)} if tracker.latency != 0.0 else {}) | (
                {"gravity_m_per_s2": [_edge(v) for v in tracker.gravity]} if tracker.gravity is not None else {})


def _fraction(percent: float | None) -> float | None:
    # Strain limits are % in the file (the key says so) and a fraction inside.
    return None if percent is None else percent / 100.0


def design_names() -> list[str]:
    """Names of the built-in designs (``activecath designs``)."""
    folder = resources.files("activecath.design") / "builtin"
    return sorted(p.name.removesuffix(".toml") for p in folder.iterdir() if p.name.endswith(".toml"))


def load_design(design: str | os.PathLike[str] | Catheter | None = None) -> Catheter:
    """A catheter from a built-in name, a TOML path, or a Catheter (returned as is).

    ``None`` gives the default design, the paper's Table I catheter ``liu2020``.

    Raises
    ------
    DesignError
        Unknown name, unreadable file, TOML syntax error, or invalid content.
    """
    if isinstance(design, Catheter):
        return design
    design = DEFAULT_DESIGN if design is None else design
    text_name = os.fspath(design)
    builtin = resources.files("activecath.design") / "builtin" / f"{text_name}.toml"
    path = Path(text_name)
    if path.is_dir():
        raise DesignError(f"design {text_name!r} is a directory, not a design file (give a .toml file "
                          f"or a built-in name: {', '.join(design_names())})")
    if path.is_file():
        source = str(path)
        try:
            raw = path.read_bytes()
        except OSError as exc:
            raise DesignError(f"{source}: cannot read: {exc.strerror}") from None
    elif "/" not in text_name and not text_name.endswith(".toml") and builtin.is_file():
        source = f"built-in design {text_name!r}"
        raw = builtin.read_bytes()
    else:
        raise DesignError(
            f"design {text_name!r}: no such file and no built-in design of that name "
            f"(built-in: {', '.join(design_names())})"
        )
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise DesignError(f"{source}: not valid TOML: {exc}") from None
    return catheter_from_dict(data, source=source)


def _edge(value: float) -> float:
    """An SI value divided back to edge units, rounded to 12 significant digits: the file then
    reads 2.5, not 2.5000000000000004, and loading it gives back the same SI value."""
    return float(f"{value:.12g}")


def _percent(fraction: float | None) -> float | None:
    return None if fraction is None else _edge(100.0 * fraction)


def _design_dict(cat: Catheter) -> dict[str, Any]:
    """The design file's mapping for ``cat`` (edge units); optional keys only where set."""
    bb = cat.backbone
    mat = bb.material
    backbone: dict[str, Any] = {
        "outer_diameter_mm": _edge(bb.outer_diameter / MM),
        "inner_diameter_mm": _edge(bb.inner_diameter / MM),
        "youngs_modulus_gpa": _edge(mat.youngs_modulus / GPA),
    }
    if mat.shear_modulus is not None:
        backbone["shear_modulus_gpa"] = _edge(mat.shear_modulus / GPA)
    else:
        backbone["poisson_ratio"] = _edge(mat.poisson_ratio)
    optional_backbone = {"density_kg_m3": mat.density,
                         "elastic_strain_limit_percent": _percent(mat.elastic_strain_limit)}
    backbone |= {k: _edge(v) for k, v in optional_backbone.items() if v is not None}
    sections = []
    for s in cat.sections:
        sec: dict[str, Any] = {
            "length_mm": _edge(s.length / MM),
            "disk_count": s.disk_count,
            "disk_thickness_mm": _edge(s.disk_thickness / MM),
            "disk_diameter_mm": _edge(s.disk_diameter / MM),
        }
        if s.disk_density is not None:
            sec["disk_density_kg_m3"] = _edge(s.disk_density)
        sections.append(sec)
    wires = []
    for w in cat.wires:
        wire: dict[str, Any] = {
            "section": w.section + 1,
            "angle_deg": _edge(w.angle / DEG),
            "routing_radius_mm": _edge(w.routing_radius / MM),
        }
        optional = {
            "diameter_mm": None if w.diameter is None else w.diameter / MM,
            "youngs_modulus_mpa": None if w.youngs_modulus is None else w.youngs_modulus / MPA,
            "free_length_mm": w.free_length / MM,
        }
        wire |= {k: _edge(v) for k, v in optional.items() if v is not None}
        wire |= {"guided": w.guided, "friction_coefficient": _edge(w.friction_coefficient)}
        limits = {"max_tension_n": w.max_tension, "elastic_strain_limit_percent": _percent(w.elastic_strain_limit)}
        wire |= {k: _edge(v) for k, v in limits.items() if v is not None}
        calibrated = {"series_compliance_mm_per_n": w.series_compliance / MM, "zero_offset_mm": w.zero_offset / MM}
        wire |= {k: _edge(v) for k, v in calibrated.items() if v != 0.0}
        wires.append(wire)
    out = {"name": cat.name, "description": cat.description, "backbone": backbone,
           "sections": sections, "wires": wires}
    if cat.tracker is not None:
        out["tracker"] = _tracker_dict(cat.tracker)
    return out


_HEADER = "# activecath design file: lengths in mm, angles in deg, moduli in GPa (backbone) and MPa (wires)\n"


def catheter_to_toml(cat: Catheter, path: str | os.PathLike[str] | None = None) -> str:
    """Write a catheter as a design file (edge units, TOML by ``tomli-w``); returns the text.

    The file is written atomically (temporary file, then rename), so an interruption never
    leaves a half-written design behind. ``load_design`` of the result gives back ``cat``.
    """
    text = _HEADER + tomli_w.dumps(_design_dict(cat))
    if path is not None:
        write_text_atomic(Path(path), text)
    return text
