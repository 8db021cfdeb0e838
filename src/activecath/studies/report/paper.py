"""The paper's printed numbers: published tables stored as package data beside their design.

Table II of Liu, Xu, Qi lives once, in ``activecath/design/builtin/liu2020_table2.json`` (entries as
printed, their source, the errata); the report and the tests read it from there.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cache
from importlib import resources
from typing import Any

from ...design.catheter import Catheter
from ...design.units import DEG

__all__ = ["LIU2020_TABLE_II", "PaperColumn", "PaperTable", "common_angles", "paper_table_for"]


@dataclass(frozen=True, slots=True, kw_only=True)
class PaperColumn:
    """One printed column of a published table, kept as printed (strings) and as numbers.

    Attributes
    ----------
    label : str
        The column's heading in the paper.
    short : str
        A short name for narrow tables.
    printed : tuple of str
        The entries exactly as printed, mm.
    counterpart : str
        The registry name of our model that answers the same question.
    errata : mapping of int to (float, str)
        Entry index -> (corrected value in mm, why).
    remark : str
        What is known about the column as a whole (e.g. that it cannot be reproduced).
    """

    label: str
    short: str
    printed: tuple[str, ...]
    counterpart: str
    errata: Mapping[int, tuple[float, str]] = field(default_factory=dict)
    remark: str = ""

    @property
    def values_mm(self) -> tuple[float, ...]:
        return tuple(float(v) for v in self.printed)


@dataclass(frozen=True, slots=True, kw_only=True)
class PaperTable:
    """A published table of wire displacement versus bending angle."""

    design: str
    source: str
    quantity: str
    angles_deg: tuple[float, ...]
    columns: tuple[PaperColumn, ...]
    note: str = ""

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> PaperTable:
        """From the package-data layout (``designs/<design>_table2.json``)."""
        return cls(
            design=data["design"],
            source=data["source"],
            quantity=data["quantity"],
            note=data.get("note", ""),
            angles_deg=tuple(float(a) for a in data["angles_deg"]),
            columns=tuple(
                PaperColumn(
                    label=c["label"],
                    short=c["short"],
                    printed=tuple(c["printed"]),
                    counterpart=c["counterpart"],
                    remark=c.get("remark", ""),
                    errata={int(e["index"]): (float(e["corrected_mm"]), e["note"]) for e in c.get("errata", ())},
                )
                for c in data["columns"]
            ),
        )

    def as_dict(self) -> dict[str, Any]:
        """For ``results.json``: the printed entries, their numbers, counterparts and errata."""
        return {
            "source": self.source,
            "quantity": self.quantity,
            "angles_deg": list(self.angles_deg),
            "columns": [
                {
                    "label": c.label,
                    "printed": list(c.printed),
                    "values_mm": list(c.values_mm),
                    "counterpart_model": c.counterpart,
                    "remark": c.remark,
                    "errata": [{"index": i, "angle_deg": self.angles_deg[i], "corrected_mm": v, "note": why}
                               for i, (v, why) in sorted(c.errata.items())],
                }
                for c in self.columns
            ],
        }


@cache
def _load(name: str) -> PaperTable:
    text = (resources.files("activecath.design") / "builtin" / name).read_text(encoding="utf-8")
    return PaperTable.from_dict(json.loads(text))


#: Table II of Liu, Xu, Qi, "Simulation and Kinematic Modelling of a Wire-driven Active
#: Interventional Catheter for PCI", as printed (package data ``design/builtin/liu2020_table2.json``).
LIU2020_TABLE_II = _load("liu2020_table2.json")

_PAPER_TABLES = {LIU2020_TABLE_II.design: LIU2020_TABLE_II}


def paper_table_for(catheter: Catheter) -> PaperTable | None:
    """The published reference table for a built-in design, if there is one.

    Only for the design exactly as built in: an edited copy that keeps the name is a different
    catheter, and the paper's numbers do not apply to it.
    """
    from ...design.files import load_design

    table = _PAPER_TABLES.get(catheter.name)
    if table is None or catheter != load_design(table.design):
        return None
    return table


def common_angles(table: PaperTable, angles_rad: Any) -> dict[int, int]:
    """``{index in the paper's table: index in angles_rad}`` for the angles both have."""
    found = {}
    for j, a in enumerate(table.angles_deg):
        for k, ours in enumerate(angles_rad):
            if abs(float(ours) / DEG - a) < 1e-6:
                found[j] = k
    return found
