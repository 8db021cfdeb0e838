"""One batch on a worker: build the design and the model, ``solve_batch``, return a table.

Runs inside a dask worker process, so it uses only the public API (``catheter_from_dict``,
``get_model``, ``Model.solve_batch``) and returns a :class:`pyarrow.Table` in edge units
(mm, deg, N, ms) with the sweep's one schema (:func:`result_schema`). Nothing here raises for
a point: a design the validation refuses or a model that refuses the design makes every row
of the batch ``status = "invalid"`` with the reason; a row that does not converge keeps
``converged = false`` and its reason. Results that are NaN are stored as null.
"""

from __future__ import annotations

import inspect
import json
import typing
from typing import Any

import numpy as np
import pyarrow as pa

from ... import __version__
from ...design.files import DesignError, catheter_from_dict
from ...design.geometry import bend_from_rotation
from ...design.units import DEG, MM, MS, NMM
from ...models import get_model
from ...models.base import BatchResult, Model, ModelInputError
from .points import Batch, Layout

__all__ = ["result_schema", "solve_batch"]

_ARROW = {"float": pa.float64(), "int": pa.int64(), "bool": pa.bool_()}


def input_columns(layout: Layout) -> list[str]:
    """The actuation's columns: ``input_tension_1_n`` or ``input_pull_1_mm`` per actuated wire."""
    unit = "n" if layout.control == "tension" else "mm"
    return [f"input_{layout.control}_{w}_{unit}" for w in layout.wires]


def result_schema(layout: Layout) -> pa.Schema:
    """Columns of every batch file of a sweep (``model`` is the hive partition, not a column)."""
    fields = [pa.field("point_id", pa.string()), pa.field("design", pa.string())]
    fields += [pa.field(c, _ARROW[layout.parameter_types[c]]) for c in layout.parameters]
    fields += [pa.field(c, pa.float64()) for c in input_columns(layout)]
    fields += [pa.field("options", pa.string())]
    return pa.schema(fields + list(_result_fields(layout)))


def _result_fields(layout: Layout) -> pa.Schema:
    """The columns a solve fills (status, reason, pose, bends, wire state, strain, time)."""
    fields = [pa.field("status", pa.string()), pa.field("converged", pa.bool_()),
              pa.field("reason", pa.string()), pa.field("warnings", pa.string())]
    numbers = ["tip_x_mm", "tip_y_mm", "tip_z_mm", "tip_bend_deg", "tip_direction_deg"]
    for k in range(1, layout.n_sections + 1):
        numbers += [f"bend_{k}_deg", f"bend_direction_{k}_deg"]
    numbers += [f"tension_{i}_n" for i in range(1, layout.n_wires + 1)]
    numbers += [f"pull_{i}_mm" for i in range(1, layout.n_wires + 1)]
    numbers += ["max_strain", "solve_time_ms"]
    return pa.schema(fields + [pa.field(c, pa.float64()) for c in numbers])


def _padded(values: np.ndarray, width: int) -> np.ndarray:
    """(B, k) -> (B, width), NaN beyond k (a base design with fewer wires or sections)."""
    out = np.full((values.shape[0], width), np.nan)
    out[:, : values.shape[1]] = values
    return out


def _result_columns(result: BatchResult, layout: Layout) -> dict[str, Any]:
    theta, beta = bend_from_rotation(np.nan_to_num(result.tip_rotations, nan=0.0))
    lost = ~np.all(np.isfinite(result.tip_rotations), axis=(1, 2))
    theta, beta = np.where(lost, np.nan, theta), np.where(lost, np.nan, beta)
    cols: dict[str, Any] = {
        "status": np.where(result.converged, "ok", "not_converged").tolist(),
        "converged": result.converged.astype(bool),
        "reason": list(result.reasons),
        "warnings": ["; ".join(w) for w in result.warnings],
        "tip_x_mm": result.tip_positions[:, 0] / MM,
        "tip_y_mm": result.tip_positions[:, 1] / MM,
        "tip_z_mm": result.tip_positions[:, 2] / MM,
        "tip_bend_deg": theta / DEG,
        "tip_direction_deg": beta / DEG,
    }
    bends = _padded(result.bending_angles / DEG, layout.n_sections)
    directions = _padded(result.bending_directions / DEG, layout.n_sections)
    for k in range(layout.n_sections):
        cols[f"bend_{k + 1}_deg"] = bends[:, k]
        cols[f"bend_direction_{k + 1}_deg"] = directions[:, k]
    tensions = _padded(result.tensions, layout.n_wires)
    pulls = _padded(result.displacements / MM, layout.n_wires)
    for i in range(layout.n_wires):
        cols[f"tension_{i + 1}_n"] = tensions[:, i]
        cols[f"pull_{i + 1}_mm"] = pulls[:, i]
    cols["max_strain"] = result.max_strain
    cols["solve_time_ms"] = result.solve_time / MS
    return cols


def _invalid_columns(n: int, reason: str, layout: Layout) -> dict[str, Any]:
    cols: dict[str, Any] = {f.name: np.full(n, np.nan) for f in _result_fields(layout) if f.type == pa.float64()}
    cols |= {"status": ["invalid"] * n, "converged": np.zeros(n, dtype=bool),
             "reason": [reason] * n, "warnings": [""] * n}
    return cols


def _solve_common(model: Model, arrays: dict[str, np.ndarray]) -> BatchResult:
    """``model.solve_batch`` as the common :class:`BatchResult`.

    A model whose own batch path is declared to return another type (``constant_curvature``'s
    result without tip poses, until issue 10 unifies them) or takes no tip loads is solved by
    the generic :meth:`Model.solve_batch` (rows in order, warm-started): the same numbers, only
    slower.
    """
    own = type(model).solve_batch
    if own is not Model.solve_batch and set(arrays) <= set(inspect.signature(own).parameters):
        try:
            declared = typing.get_type_hints(own).get("return")
        except (NameError, TypeError):  # an annotation that does not resolve: call and look
            declared = None
        if declared is None or declared is BatchResult:
            result = model.solve_batch(**arrays)
            if isinstance(result, BatchResult):
                return result
    return Model.solve_batch(model, **arrays)


def _solve_rows(model: Model, batch: Batch) -> dict[str, Any]:
    layout = batch.layout
    values = np.asarray(batch.actuations, dtype=np.float64)
    command = np.full((len(values), model.catheter.wire_count), np.nan)
    command[:, [w - 1 for w in layout.wires]] = values * (MM if layout.control == "pull" else 1.0)
    arrays = {"tensions" if layout.control == "tension" else "displacements": command}
    force = np.asarray(batch.tip_force_n, dtype=np.float64)
    moment = np.asarray(batch.tip_moment_nmm, dtype=np.float64) * NMM
    if np.any(force) or np.any(moment):
        arrays |= {"tip_forces": force, "tip_moments": moment}
    try:
        return _result_columns(_solve_common(model, arrays), layout)
    except ModelInputError:
        pass  # some row is refused: solve row by row so that each refusal is recorded alone
    parts = []
    for b in range(len(values)):
        row = {k: (v[b : b + 1] if v.ndim == 2 else v) for k, v in arrays.items()}
        try:
            parts.append(_result_columns(_solve_common(model, row), layout))
        except ModelInputError as exc:
            parts.append(_invalid_columns(1, str(exc), layout))
    return {k: np.concatenate([np.asarray(p[k]) for p in parts]) for k in parts[0]}


def solve_batch(batch: Batch) -> tuple[str, pa.Table]:
    """Solve one batch; returns this worker's activecath version and the batch's table."""
    layout = batch.layout
    schema = result_schema(layout)
    n = len(batch.point_ids)
    described = ", ".join(f"{layout.parameters[c]} = {v!r}" for c, v in batch.parameters.items())
    try:
        catheter = catheter_from_dict(batch.design_data,
                                      source=f"{batch.design}" + (f" with {described}" if described else ""))
        model = get_model(batch.model, catheter, **batch.options)
    except (DesignError, ModelInputError) as exc:
        results = _invalid_columns(n, str(exc), layout)
    else:
        results = _solve_rows(model, batch)
    values = np.asarray(batch.actuations, dtype=np.float64).reshape(n, len(layout.wires))
    columns: dict[str, Any] = {
        "point_id": list(batch.point_ids),
        "design": [batch.design] * n,
        **{c: [v] * n for c, v in batch.parameters.items()},
        **{c: values[:, j] for j, c in enumerate(input_columns(layout))},
        "options": [json.dumps(batch.options, sort_keys=True)] * n,
        **results,
    }
    arrays = [pa.array(columns[f.name], type=f.type, from_pandas=True) for f in schema]
    return __version__, pa.Table.from_arrays(arrays, schema=schema)
