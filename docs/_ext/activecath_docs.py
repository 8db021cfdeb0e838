"""Sphinx extension: pages generated from the code at build time, so they cannot drift.

- ``reference/design_file.md``: every key of a design file, from the pydantic schema
  (:class:`activecath.design.files.DesignSpec`: type, required or default, allowed range) with the
  meaning taken from the numpydoc ``Parameters`` of the SI dataclass the key becomes
  (``outer_diameter_mm`` -> :class:`activecath.Backbone` ``outer_diameter``).
- ``reference/models.md``: every registered model with what it accepts (``capabilities``), its
  ``assumptions`` and ``references``, read from the model classes.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from numpydoc.docscrape import NumpyDocString

import activecath
from activecath.design import files as config, catheter as design
from activecath.models import model_class, model_names

#: Unit suffixes of design-file keys, as the design files spell them, and what they mean.
UNIT_SUFFIXES = {"_mm": "mm", "_deg": "deg", "_gpa": "GPa", "_mpa": "MPa", "_kg_m3": "kg/m³"}

#: Which SI dataclasses document the keys of each table of the file.
TABLE_CLASSES: dict[str, tuple[str, tuple[type, ...]]] = {
    "DesignSpec": ("(top level)", (design.Catheter,)),
    "BackboneSpec": ("[backbone]", (design.Backbone, design.Material)),
    "SectionSpec": ("[[sections]]", (design.Section,)),
    "WireSpec": ("[[wires]]", (design.Wire,)),
}

#: Keys whose meaning in the file differs from (or is not said by) the SI field's docstring.
FILE_MEANINGS = {
    "section": "Section (1-based, file order) whose last disk the wire ends at.",
    "outer_diameter_mm": "Outer diameter of the backbone (rod or tube).",
    "inner_diameter_mm": "Inner diameter of the backbone; 0 for a solid rod.",
    "disk_diameter_mm": "Outer diameter of the section's disks; the wires must be routed inside it.",
    "youngs_modulus_gpa": "Young's modulus E of the backbone material.",
    "poisson_ratio": "Poisson's ratio, in (-1, 0.5]; gives the shear modulus when `shear_modulus_gpa` is "
                     "not given (default 0.3).",
    "shear_modulus_gpa": "Shear modulus G; default E / (2 (1 + poisson_ratio)). Give this or `poisson_ratio`.",
    "density_kg_m3": "Density of the backbone material; needed only for gravity and dynamics.",
    "disk_density_kg_m3": "Density of the disks (multibody model, gravity); omitted = the backbone's.",
    "angle_deg": "Position of the wire around the backbone, from +x toward +y.",
    "diameter_mm": "Wire diameter (its cross-section for the stretch; the drawn wire).",
    "youngs_modulus_mpa": "Young's modulus of the wire; omitted = inextensible. Needs `diameter_mm`.",
}

#: SI unit words at the start or end of a docstring phrase (the unit column gives the file's).
_SI_WORDS = [(re.compile(r"^(m|Pa|N|rad|kg/m\^3)\s*[;,.]\s*"), ""), (re.compile(r",\s*m(?=[ ;,.)]|$)"), ""),
             (re.compile(r"\s+in Pa\b"), "")]


def _file_meaning(text: str) -> str:
    for pattern, repl in _SI_WORDS:
        text = pattern.sub(repl, text)
    return text[:1].upper() + text[1:]


TOP_LEVEL_MEANINGS = {  # Catheter's docstring has no Parameters section; these two are plain
    "name": "Name of the design (shown by `activecath designs` and in reports).",
    "description": "One line saying what the design is and where it comes from.",
    "backbone": "The elastic backbone (table `[backbone]`).",
    "sections": "Bending sections, base to tip (tables `[[sections]]`).",
    "wires": "Wires in file order, numbered from 1 (tables `[[wires]]`).",
}


def _parameter_docs(classes: tuple[type, ...]) -> dict[str, str]:
    out: dict[str, str] = {}
    for cls in classes:
        for param in NumpyDocString(cls.__doc__ or "")["Parameters"]:
            text = " ".join(" ".join(param.desc).split())
            for name in param.name.split(","):
                out.setdefault(name.strip(), text)
    return out


def _split_unit(key: str) -> tuple[str, str]:
    for suffix, unit in UNIT_SUFFIXES.items():
        if key.endswith(suffix):
            return key[: -len(suffix)], unit
    return key, ""


def _type_and_range(prop: dict[str, Any]) -> tuple[str, str]:
    options = prop.get("anyOf", [prop])
    kinds, limits = [], []
    for option in options:
        kind = option.get("type")
        if kind == "null":
            continue
        if "$ref" in option:
            kind = "table"
        if kind == "array":
            kind = "array of tables"
        kinds.append(kind or "value")
        for word, symbol in (("exclusiveMinimum", ">"), ("minimum", ">="), ("exclusiveMaximum", "<"),
                             ("maximum", "<="), ("minLength", "length >="), ("minItems", "at least")):
            if word in option:
                limits.append(f"{symbol} {option[word]:g}" if isinstance(option[word], float)
                              else f"{symbol} {option[word]}")
    nullable = any(o.get("type") == "null" for o in options)
    kind = " or ".join(dict.fromkeys(kinds)) + (" (optional)" if nullable else "")
    return kind, ", ".join(limits)


def design_file_page() -> str:
    schema = config.DesignSpec.model_json_schema()
    defs = schema.get("$defs", {})
    tables = [("DesignSpec", schema)] + [(name, defs[name]) for name in ("BackboneSpec", "SectionSpec", "WireSpec")]
    lines = [
        "# Design-file reference",
        "",
        "A design file is TOML. Every key carries its unit in its name (`length_mm`); activecath "
        "converts to SI on reading (`activecath.design.units`), and unknown keys are errors, so a typo is "
        "never silently ignored. This page is generated from the schema "
        "(`activecath.design.files.DesignSpec`) and the docstrings of the SI dataclasses each key becomes, "
        "every time the documentation is built. Values are in the unit of the *unit* column."
        "",
    ]
    for name, table in tables:
        title, classes = TABLE_CLASSES[name]
        meanings = _parameter_docs(classes)
        required = set(table.get("required", []))
        lines += [f"## `{title}`", "", "| key | unit | type | required / default | allowed | meaning |",
                  "| --- | --- | --- | --- | --- | --- |"]
        for key, prop in table["properties"].items():
            base, unit = _split_unit(key)
            kind, allowed = _type_and_range(prop)
            need = "required" if key in required else f"default `{prop.get('default')!r}`"
            meaning = TOP_LEVEL_MEANINGS.get(key) if name == "DesignSpec" else None
            meaning = meaning or FILE_MEANINGS.get(key) or _file_meaning(meanings.get(base) or meanings.get(key) or "")
            meaning = re.sub(r"\s+", " ", meaning).replace("|", "\\|")
            lines.append(f"| `{key}` | {unit} | {kind} | {need} | {allowed} | {meaning} |")
        lines.append("")
    example = (Path(activecath.__file__).parent / "design" / "builtin" / "liu2020.toml").read_text()
    lines += ["## Example: the built-in `liu2020`", "", "```toml", example.rstrip(), "```", ""]
    return "\n".join(lines)


def models_page() -> str:
    lines = [
        "# Models at a glance",
        "",
        "Generated from the model classes when the documentation is built: what each model "
        "accepts (`Model.capabilities`), the assumptions it states and the sources it cites. "
        "The pages under *Models* give each model's derivation and validation.",
        "",
    ]
    for name in model_names():
        try:
            cls = model_class(name)
        except Exception as exc:  # noqa: BLE001 (say why, keep building)
            lines += [f"## `{name}`", "", f"Not available in this build: {exc}", ""]
            continue
        caps = cls.capabilities
        accepts = [label for flag, label in (
            (caps.displacement_control, "wire pulls"), (caps.tension_control, "wire tensions"),
            (caps.mixed_control, "mixed pull and tension"), (caps.tip_force, "tip force"),
            (caps.tip_moment, "tip moment"), (caps.gravity, "gravity")) if flag]
        summary = (cls.__doc__ or "").strip().splitlines()[0] if cls.__doc__ else ""
        lines += [f"## `{name}`", "", summary, "", f"**Accepts:** {', '.join(accepts)}.", ""]
        if cls.assumptions:
            lines += ["**Assumptions:**", ""] + [f"- {a}" for a in cls.assumptions] + [""]
        if cls.references:
            lines += ["**References:**", ""] + [f"- {r}" for r in cls.references] + [""]
    return "\n".join(lines)


def _write_if_changed(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    if not path.exists() or path.read_text() != text:
        path.write_text(text)


def _generate(app) -> None:
    out = Path(app.srcdir) / "reference"
    _write_if_changed(out / "design_file.md", design_file_page())
    _write_if_changed(out / "models.md", models_page())


def setup(app) -> dict[str, Any]:
    app.connect("builder-inited", _generate)
    return {"parallel_read_safe": True, "version": activecath.__version__}
