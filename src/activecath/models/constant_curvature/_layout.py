"""The catheter as the constant-curvature kernels see it: flat float64 tables built once.

Everything here depends only on the design and the options, never on an actuation, so a
model builds it in its constructor and the kernels read it for every solve. Set-up is
vectorized over disks (a 10,000-disk design takes milliseconds, not seconds).

Tables
------
pieces
    The drawn backbone in order, each piece one circular arc (or straight): ``piece_sec``,
    ``piece_len``, ``piece_rate``, ``piece_start``. A piece's curvature vector is
    ``rate * b_k`` for the bend vector ``b_k`` of its section k. With
    ``bending_region="section"`` a section is one piece of rate ``1 / L_k`` (the paper's arc);
    with ``"gaps"`` the disks are straight pieces (rate 0) and each gap bends at ``1 / L_flex,k``.
chord types
    Every disk and gap as a (section, length, rate) type with a multiplicity: a guided wire's
    chord length is a sum over the types of the sections it passes.
disk pairs
    Consecutive disks as up to three arcs between their centres, deduplicated, with the bend
    angle below which their rims cannot touch (a cheap bound that lets most configurations
    skip the exact rim test; see :func:`_safe_pair_angle`).
samples
    Backbone arc lengths for a :class:`~activecath.models.base.Shape`: every face, section end
    and ``points_per_span`` points per disk and gap, fewer on long chains (``max_samples``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ...design.catheter import Catheter
from ...design.routing import wire_face_arc_lengths

__all__ = ["Layout", "build_layout"]


@dataclass(frozen=True, slots=True)
class Layout:
    """Flat tables of one catheter for the kernels (see the module docstring). SI units."""

    n_sec: int
    n_wires: int
    # sections
    sec_flexible: NDArray[np.float64]
    kinv: NDArray[np.float64]          # L_flex / EI per bend component (2 n_sec,), rad per N m
    geo_rate: NDArray[np.float64]      # drawn curvature per unit bend angle where it bends, 1/m
    ds_max: NDArray[np.float64]        # largest sample spacing where a section bends, m
    # wires
    A: NDArray[np.float64]             # (n_w, 2 n_sec), Delta = A b for arc routing
    G0: NDArray[np.float64]            # A K^-1 A^T, m/N
    compliance: NDArray[np.float64]    # m/N, 0 = inextensible
    inside: NDArray[np.float64]        # straight inside length, m
    offsets: NDArray[np.float64]       # (n_w, 2) routing offsets r (cos a, sin a)
    wire_sec: NDArray[np.int64]
    max_tension: NDArray[np.float64]   # inf where the design gives none
    axial_stiffness: NDArray[np.float64]
    wire_strain_limit: NDArray[np.float64]
    unguided: NDArray[np.float64]      # (n_w, 9) see _unguided_table
    # drawn backbone
    piece_sec: NDArray[np.int64]
    piece_len: NDArray[np.float64]
    piece_rate: NDArray[np.float64]
    piece_start: NDArray[np.float64]
    # chords
    type_sec: NDArray[np.int64]
    type_len: NDArray[np.float64]
    type_rate: NDArray[np.float64]
    type_count: NDArray[np.float64]
    # disk rims
    pair_pieces: NDArray[np.float64]   # (n_pt, 3, 3): section, length, rate per sub-arc
    pair_info: NDArray[np.float64]     # (n_pt, 4): half thickness below, above, rim radius, safe angle
    # limits
    outer_radius: float
    backbone_strain_limit: float
    # shape samples
    s: NDArray[np.float64]
    query: NDArray[np.float64]         # samples and disk centres, sorted
    query_order: NDArray[np.int64]     # query[k] is (samples ++ centres)[query_order[k]]
    sample_strain_rate: NDArray[np.float64]  # 1/L_flex where the sample's span bends, else 0
    sample_sec: NDArray[np.int64]
    wire_faces: tuple[NDArray[np.int64], ...]  # indices into s of each wire's holes

    @property
    def n_b(self) -> int:
        return 2 * self.n_sec


def build_layout(cat: Catheter, bending_region: str, points_per_span: int, max_samples: int) -> Layout:
    """All tables for ``cat`` (see :class:`Layout`)."""
    n_sec = len(cat.sections)
    sec_length = np.array([s.length for s in cat.sections])
    sec_flexible = cat.flexible_lengths
    kinv = np.repeat(sec_flexible / cat.backbone.bending_stiffness, 2)
    disks = cat.disk_spans
    disk_sec = cat.disk_sections
    gaps = np.column_stack([disks[:-1, 1], disks[1:, 0]])
    gap_sec = disk_sec[1:]  # a gap belongs to the section of the disk that closes it

    # spans in order: disk 0, gap 0, disk 1, gap 1, ..., zero-thickness disks left out
    n_d = len(disks)
    span_lo = np.empty(2 * n_d - 1)
    span_hi = np.empty(2 * n_d - 1)
    span_sec = np.empty(2 * n_d - 1, dtype=np.int64)
    span_gap = np.zeros(2 * n_d - 1, dtype=bool)
    span_lo[0::2], span_hi[0::2], span_sec[0::2] = disks[:, 0], disks[:, 1], disk_sec
    span_lo[1::2], span_hi[1::2], span_sec[1::2] = gaps[:, 0], gaps[:, 1], gap_sec
    span_gap[1::2] = True
    keep = span_hi > span_lo
    span_lo, span_hi, span_sec, span_gap = span_lo[keep], span_hi[keep], span_sec[keep], span_gap[keep]
    span_len = span_hi - span_lo

    if bending_region == "gaps":
        geo_rate = 1.0 / sec_flexible
        span_rate = np.where(span_gap, geo_rate[span_sec], 0.0)
        piece_sec, piece_len, piece_rate, piece_start = span_sec, span_len, span_rate, span_lo
    else:
        geo_rate = 1.0 / sec_length
        span_rate = geo_rate[span_sec]
        piece_sec = np.arange(n_sec, dtype=np.int64)
        piece_len, piece_rate, piece_start = sec_length, geo_rate, cat.section_starts

    # chord types: (section, length, rate) with multiplicity, lengths equal to rounding merged
    key = np.column_stack([span_sec, np.round(span_len, 15), span_rate])
    types, inverse = np.unique(key, axis=0, return_inverse=True)
    type_len = np.bincount(inverse.ravel(), weights=span_len, minlength=len(types))
    type_count = np.bincount(inverse.ravel(), minlength=len(types)).astype(float)
    type_len = type_len / type_count  # mean of the merged lengths

    # samples: faces, section ends and points per span, fewer on long chains
    per = max(1, min(points_per_span, max_samples // max(len(span_lo), 1)))
    frac = np.arange(per + 1) / per
    pts = span_lo[:, None] + span_len[:, None] * frac[None, :]
    s = np.unique(np.concatenate([pts.ravel(), disks.ravel(), cat.section_ends, [0.0]]))
    s = s[s <= cat.length + 1e-15]
    # the span each sample belongs to: the one that ends at or after it (a face sample takes
    # the span that closes there), as the gate's discrete turning sees the interval before it
    span_of = np.clip(np.searchsorted(span_hi, s - 1e-15), 0, len(span_hi) - 1)
    sample_sec = span_sec[span_of]
    sample_strain_rate = np.where(span_gap[span_of], 1.0 / sec_flexible[sample_sec], 0.0)
    ds = np.diff(s)
    ds_max = np.zeros(n_sec)
    bent = span_rate[span_of[1:]] > 0
    np.maximum.at(ds_max, sample_sec[1:][bent], ds[bent])

    centres = disks.mean(axis=1)
    both = np.concatenate([s, centres])
    order = np.argsort(both, kind="stable")

    wires = cat.wires
    offsets = cat.wire_offsets[:, :2].copy()
    A = np.zeros((cat.wire_count, 2 * n_sec))
    for i, w in enumerate(wires):
        A[i, : 2 * (w.section + 1)] = np.tile(offsets[i], w.section + 1)
    G0 = (A * kinv[None, :]) @ A.T
    faces = tuple(np.searchsorted(s, wire_face_arc_lengths(cat, i) - 1e-15) for i in range(cat.wire_count))

    pair_pieces, pair_info = _disk_pairs(cat, disks, disk_sec, gaps, gap_sec, geo_rate, bending_region)
    lim = cat.backbone.material.elastic_strain_limit
    return Layout(
        n_sec=n_sec,
        n_wires=cat.wire_count,
        sec_flexible=sec_flexible,
        kinv=kinv,
        geo_rate=geo_rate,
        ds_max=ds_max,
        A=A,
        G0=G0,
        compliance=cat.wire_compliances,
        inside=cat.wire_inside_lengths.astype(float),
        offsets=offsets,
        wire_sec=cat.wire_sections,
        max_tension=np.array([math.inf if w.max_tension is None else w.max_tension for w in wires]),
        axial_stiffness=np.array([w.axial_stiffness for w in wires]),
        wire_strain_limit=np.array([math.inf if w.elastic_strain_limit is None else w.elastic_strain_limit
                                    for w in wires]),
        unguided=_unguided_table(cat, disks, disk_sec, span_rate_of=lambda k: (
            0.0 if bending_region == "gaps" else geo_rate[k])),
        piece_sec=np.ascontiguousarray(piece_sec, dtype=np.int64),
        piece_len=np.ascontiguousarray(piece_len, dtype=float),
        piece_rate=np.ascontiguousarray(piece_rate, dtype=float),
        piece_start=np.ascontiguousarray(piece_start, dtype=float),
        type_sec=np.ascontiguousarray(types[:, 0], dtype=np.int64),
        type_len=np.ascontiguousarray(type_len),
        type_rate=np.ascontiguousarray(types[:, 2]),
        type_count=np.ascontiguousarray(type_count),
        pair_pieces=pair_pieces,
        pair_info=pair_info,
        outer_radius=cat.backbone.outer_radius,
        backbone_strain_limit=math.inf if lim is None else float(lim),
        s=s,
        query=both[order],
        query_order=order,
        sample_strain_rate=sample_strain_rate,
        sample_sec=sample_sec,
        wire_faces=faces,
    )


def _unguided_table(cat: Catheter, disks, disk_sec, span_rate_of) -> NDArray[np.float64]:
    """Per wire ``[unguided, s_a, s_b, base_sec, base_len, base_rate, end_sec, end_len, end_rate]``.

    An unguided wire (chord routing) runs straight inside the base plate, in one straight
    segment from the base plate's upper face (s_a) to its end disk's lower face (s_b), and
    straight inside the end disk. The disks are chords of their own span (straight in
    ``"gaps"`` mode, arcs of the section in ``"section"`` mode).
    """
    out = np.zeros((cat.wire_count, 9))
    ends = cat.section_ends
    for i, w in enumerate(cat.wires):
        if w.guided:
            continue
        last = int(np.flatnonzero(np.abs(disks[:, 1] - ends[w.section]) < 1e-12)[0])
        out[i] = (1.0, disks[0, 1], disks[last, 0], disk_sec[0], disks[0, 1] - disks[0, 0],
                  span_rate_of(disk_sec[0]), disk_sec[last], disks[last, 1] - disks[last, 0],
                  span_rate_of(disk_sec[last]))
    return out


def _disk_pairs(cat: Catheter, disks, disk_sec, gaps, gap_sec, geo_rate, bending_region):
    """Consecutive disks as up to three arcs between their centres, deduplicated.

    Returns ``pieces`` (n_types, 3, 3) rows ``[section, length, rate]`` (length 0 = unused) and
    ``info`` (n_types, 4) ``[half thickness below, half above, rim radius above, safe angle]``.
    """
    half = 0.5 * (disks[:, 1] - disks[:, 0])
    rim = np.array([s.disk_diameter for s in cat.sections])[disk_sec] * 0.5
    n = len(disks) - 1
    if n < 1:
        return np.zeros((0, 3, 3)), np.zeros((0, 4))
    gap_len = gaps[:, 1] - gaps[:, 0]
    if bending_region == "gaps":
        r_lo = np.zeros(n)
        r_gap = geo_rate[gap_sec]
        r_hi = np.zeros(n)
    else:
        r_lo, r_gap, r_hi = geo_rate[disk_sec[:-1]], geo_rate[gap_sec], geo_rate[disk_sec[1:]]
    raw = np.zeros((n, 3, 3))
    raw[:, 0] = np.column_stack([disk_sec[:-1], half[:-1], r_lo])
    raw[:, 1] = np.column_stack([gap_sec, gap_len, r_gap])
    raw[:, 2] = np.column_stack([disk_sec[1:], half[1:], r_hi])
    # merge neighbours of one arc (same section and rate, or both straight); drop empty ones
    merged = np.zeros_like(raw)
    for j in range(n):
        out = 0
        for piece in raw[j]:
            if piece[1] <= 0.0:
                continue
            if out and (merged[j, out - 1, 2] == piece[2] == 0.0 or (
                    merged[j, out - 1, 0] == piece[0] and merged[j, out - 1, 2] == piece[2])):
                merged[j, out - 1, 1] += piece[1]
                continue
            merged[j, out] = piece
            out += 1
    info = np.column_stack([half[:-1], half[1:], rim[1:], np.zeros(n)])
    key = np.concatenate([np.round(merged.reshape(n, 9), 15), np.round(info[:, :3], 15)], axis=1)
    _, first = np.unique(key, axis=0, return_index=True)
    first = np.sort(first)
    pieces, info = merged[first], info[first]
    info[:, 3] = [_safe_pair_angle(p, i) for p, i in zip(pieces, info, strict=True)]
    return np.ascontiguousarray(pieces), np.ascontiguousarray(info)


def _safe_pair_angle(pieces: NDArray[np.float64], info: NDArray[np.float64]) -> float:
    """Total bend between two disk centres below which their rims cannot touch.

    With the tangent turned by at most phi along the centre-to-centre length ``ds``, the rim of
    the upper disk sits at least ``ds cos(phi) - h_lo - h_hi - rho sin(phi)`` above the lower
    disk's top face, and ``cos phi >= 1 - phi^2/2``, ``sin phi <= phi``; so the rims are apart
    while ``ds phi^2 / 2 + rho phi`` stays below the free gap ``ds - h_lo - h_hi``.
    """
    ds = float(pieces[:, 1].sum())
    free = ds - info[0] - info[1]
    rho = info[2]
    if free <= 0.0 or ds <= 0.0:
        return 0.0
    phi = (-rho + math.sqrt(rho * rho + 2.0 * ds * free)) / ds
    return min(0.999 * phi, 0.5 * math.pi)
