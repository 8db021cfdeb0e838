"""The discussion of a study, generated from its numbers (Markdown paragraphs).

Only verified answers (``CaseResult.usable``: status ``"ok"``) are compared, ranged or quoted
as results; flagged and failed cases are listed as such with their reasons.
"""

from __future__ import annotations

import math

import numpy as np

from ...design.units import DEG, MM
from ..compare import Comparison, Study
from .paper import PaperTable, common_angles
from .rows import angle_deg

__all__ = ["assumptions_paragraph", "design_discussion", "discussion", "ours", "paper_sentences", "with_results"]


def _values(study: Study, name: str, quantity: str) -> np.ndarray:
    """A quantity over the angles; NaN where there is no verified result (a flagged one is
    never compared as if it were good) and at a zero target angle (everything is zero there:
    nothing to compare, and rounding noise is no disagreement)."""
    return np.array([getattr(c, quantity) if c.usable and c.target_angle > 0 else np.nan
                     for c in study.for_model(name)])


def with_results(study: Study) -> list[str]:
    """Models with at least one verified (usable) case, in the study's order."""
    return [m for m in study.model_names if any(c.usable for c in study.for_model(m))]


def _relative_spread(values: np.ndarray) -> float:
    finite = values[np.isfinite(values)]
    if finite.size < 2 or np.max(np.abs(finite)) == 0:
        return 0.0
    return float((finite.max() - finite.min()) / np.mean(np.abs(finite)))


def _pair_difference(a: np.ndarray, b: np.ndarray) -> tuple[float, int]:
    """Largest relative difference |a - b| / mean(|a|, |b|) over the non-zero angles, and where."""
    mean = 0.5 * (np.abs(a) + np.abs(b))
    mask = np.isfinite(a) & np.isfinite(b) & (mean > 0)
    if not np.any(mask):
        return math.nan, -1
    rel = np.where(mask, np.abs(a - b) / np.where(mean > 0, mean, 1.0), -np.inf)
    k = int(np.argmax(rel))
    return float(rel[k]), k


def _agreeing_groups(study: Study, names: list[str], quantity: str, threshold: float) -> list[list[str]]:
    """Models whose ``quantity`` agrees pairwise within ``threshold`` at every angle (greedy
    complete-linkage groups, registry order)."""
    groups: list[list[str]] = []
    for name in names:
        for group in groups:
            if all(_pair_difference(_values(study, name, quantity), _values(study, g, quantity))[0]
                   <= threshold for g in group):
                group.append(name)
                break
        else:
            groups.append([name])
    return groups


def _closed_form_sentence(study: Study, names: list[str], top: int) -> str:
    """Each model at the largest angle against the two closed forms every reader knows."""
    cat = study.catheter
    w = study.wire
    angle = float(study.angles[top])
    arc = float(cat.wire_radii[w]) * angle  # eq. (5) at beta = alpha: r theta
    beam = angle / DEG * float(cat.tension_per_degree[w])  # linear beam law
    parts_s, parts_t = [], []
    excess, deficit = [], []
    for m in names:
        case = study.result(m, top)
        if case.usable and angle > 0:
            ds = case.wire_shortening / arc - 1
            dt = case.wire_tension / beam - 1
            parts_s.append(f"`{m}` {100 * ds:+.1f} %")
            parts_t.append(f"`{m}` {100 * dt:+.1f} %")
            excess += [m] if ds > 0.005 else []
            deficit += [m] if dt < -0.005 else []
    if not parts_s:
        return ""
    text = (f"Against the closed forms at {angle / DEG:g}°: the shortening relative to eq. (5)'s "
            f"r·θ = {_mm(arc)} is " + ", ".join(parts_s) + "; the tension relative to the linear "
            f"beam law θ·EI/(r·L_flex) = {beam:.3f} N is " + ", ".join(parts_t) + ".")
    if excess:
        text += (f" The shortening of {', '.join(f'`{m}`' for m in excess)} exceeds r·θ because "
                 "a wire that runs straight between the disk holes cuts the corner of the offset "
                 "arc.")
    if deficit:
        text += (f" {', '.join(f'`{m}`' for m in deficit)} need less tension than the beam law: "
                 "a straight wire segment stands off farther than r from the bent backbone between "
                 "the disks, so the same tension makes a larger moment.")
    return text


def _pct(x: float) -> str:
    return f"{100 * x:.2g} %" if x < 0.1 else f"{100 * x:.0f} %"


def _mm(x: float) -> str:
    return f"{x / MM:.3f} mm"


def discussion(study: Study, *, assumptions: bool = True) -> list[str]:
    """Paragraphs (Markdown) generated from the numbers: agreement, divergence, and why
    (``assumptions=False`` leaves out the models' assumptions, e.g. when a comparison of
    several designs states them once)."""
    names = with_results(study)
    out: list[str] = []
    missing = [m for m in study.models if m.name not in names]
    if missing:
        out.append("Not compared: " + "; ".join(
            f"`{m.name}` ({m.reason or 'failed at every angle'})" for m in missing) + ".")
    if not names:
        out.append("No model produced a verified result, so there is nothing to compare.")
        return out
    order = np.argsort(study.angles)
    top = int(order[-1])
    top_deg = study.angles[top] / DEG
    if len(names) == 1:
        out.append(f"Only `{names[0]}` produced verified results; there is no second model to compare it with.")
    else:
        for quantity, what, threshold in (
            ("wire_shortening", "the wire shortening (Table II's quantity)", 0.01),
            ("wire_tension", "the wire tension", 0.02),
        ):
            groups = _agreeing_groups(study, names, quantity, threshold)
            agree = [g for g in groups if len(g) > 1]
            text = []
            for j, g in enumerate(agree):
                worst = max(_pair_difference(_values(study, a, quantity), _values(study, b, quantity))[0]
                            for i, a in enumerate(g) for b in g[i + 1:])
                members = " and ".join(f"`{m}`" for m in g) if len(g) == 2 else \
                    ", ".join(f"`{m}`" for m in g)
                if j == 0:
                    text.append(f"{members} agree on {what} within {_pct(worst)} at every angle")
                else:
                    text.append(f"so do {members} (within {_pct(worst)})")
            if not agree:
                text.append(f"no two models agree on {what} within {_pct(threshold)} at every angle")
            # Where the models part: the first angle at which the spread exceeds the threshold.
            spreads = [(k, _relative_spread(np.array([_values(study, m, quantity)[k] for m in names])))
                       for k in order if study.angles[k] > 0]
            parted = [(k, s) for k, s in spreads if s > threshold]
            values_top = {m: _values(study, m, quantity)[top] for m in names}
            finite_top = {m: v for m, v in values_top.items() if math.isfinite(v)}
            sentence = "; ".join(text) + "."
            if parted:
                k0, s0 = parted[0]
                sentence += (f" The models part beyond {_pct(threshold)} from "
                             f"{study.angles[k0] / DEG:g}° on (spread {_pct(s0)} there)")
                if len(finite_top) >= 2:
                    low = min(finite_top, key=finite_top.get)
                    high = max(finite_top, key=finite_top.get)
                    unit = _mm if quantity != "wire_tension" else (lambda x: f"{x:.3f} N")
                    sentence += (f"; at {top_deg:g}° they range from {unit(finite_top[low])} "
                                 f"(`{low}`) to {unit(finite_top[high])} (`{high}`), "
                                 f"{_pct(_relative_spread(np.array(list(finite_top.values()))))} apart")
                sentence += "."
            out.append(sentence[0].upper() + sentence[1:])
        out.append(_closed_form_sentence(study, names, top))
        tips = {m: study.result(m, top).tip_position for m in names if study.result(m, top).usable}
        if len(tips) >= 2:
            pairs = [(np.linalg.norm(tips[a] - tips[b]), a, b)
                     for i, a in enumerate(tips) for b in list(tips)[i + 1:]]
            dist, a, b = max(pairs)
            out.append(f"At the same tip angle the tip positions differ by up to {_mm(dist)} "
                       f"(`{a}` vs `{b}` at {top_deg:g}°, {_pct(dist / study.catheter.length)} of the "
                       "catheter length): the models bend the same angle along differently "
                       "shaped curves.")
    # Stretch: the puller travels more than the wire shortens.
    compliance = float(study.catheter.wire_compliances[study.wire])
    stretch = []
    for m in names:
        case = study.result(m, top)
        if case.usable and case.wire_pull > 0:
            stretch.append(f"`{m}` {_mm(case.wire_pull)}, {_mm(case.wire_pull - case.wire_shortening)} more "
                           f"than the shortening (T·L/EA = {_mm(case.wire_tension * compliance)})")
    if stretch:
        larger = [m for m in names if study.result(m, top).usable
                  and study.result(m, top).wire_pull > 2 * study.result(m, top).wire_shortening]
        tail = (f"; with this wire ({compliance / MM:.3g} mm/N) it exceeds the shortening itself"
                f"{' for every model' if len(larger) == len(stretch) else ' for ' + ', '.join(larger)}"
                if larger else "")
        out.append(f"At {top_deg:g}° the puller travels " + "; ".join(stretch) + ". The difference is "
                   "the wire's own stretch, which the paper's Table II leaves out" + tail + ".")
    strains = {m: study.result(m, top).max_strain for m in names if study.result(m, top).usable}
    if strains:
        hi = max(strains, key=strains.get)
        out.append(f"The largest backbone surface strain at {top_deg:g}° is "
                   f"{100 * strains[hi]:.2f} % (`{hi}`).")
    failed = [c for c in study.results if c.status in ("failed", "not_converged")]
    if failed:
        out.append("Cases without a converged result: " + "; ".join(
            f"`{c.model}` at {angle_deg(c.target_angle):g}° ({c.status}: {c.reason})" for c in failed) + ".")
    warned = []
    for m in names:
        cases = sorted((c for c in study.for_model(m) if c.usable and c.warnings), key=lambda c: c.target_angle)
        if cases:
            at = ", ".join(f"{angle_deg(c.target_angle):g}°" for c in cases)
            last = cases[-1]
            warned.append(f"`{m}` at {at} (at {angle_deg(last.target_angle):g}°: {'; '.join(last.warnings)})")
    if warned:
        out.append("Possible but unwise — the models' warnings: " + "; ".join(warned) + ".")
    if assumptions:
        out.append(assumptions_paragraph(study, names))
    return [p for p in out if p]


def assumptions_paragraph(study: Study, names: list[str]) -> str:
    """Why the models differ: each model's own stated ``assumptions`` (empty if none)."""
    why = [f"- `{m.name}`: " + "; ".join(m.assumptions) + "."
           for m in study.models if m.name in names and m.assumptions]
    return "Why they differ — what each model assumes (from its `assumptions`):\n" + "\n".join(why) if why else ""


def _entry(study: Study, name: str):
    try:
        return study.entry(name)
    except KeyError:
        return None


def ours(study: Study, name: str, k: int) -> float | None:
    if name not in study.model_names:
        return None
    case = study.result(name, k)
    return case.wire_shortening / MM if case.usable else None


def paper_sentences(study: Study, table: PaperTable) -> list[str]:
    """Sentences on how each printed column compares with its counterpart model, and how every
    model compares with the paper's reference column (verified results only)."""
    idx = common_angles(table, study.angles)
    if not idx:
        printed = ", ".join(f"{a:g}" for a in table.angles_deg)
        return [f"None of the study's angles is one of the paper's ({printed}°), "
                "so the printed values are not compared."]
    sentences: list[str] = []
    for c in table.columns:
        pairs = [(j, ours(study, c.counterpart, k)) for j, k in sorted(idx.items())]
        pairs = [(j, v) for j, v in pairs if v is not None]
        if not pairs:
            entry = _entry(study, c.counterpart)
            why = f" ({entry.reason})" if entry is not None and entry.reason else ""
            sentences.append(f"The paper's column “{c.label}” has no counterpart result here: "
                             f"`{c.counterpart}` is not available or failed{why}.")
            continue
        diffs = [(abs(v - c.values_mm[j]), j, v) for j, v in pairs]
        corrected = [(abs(v - c.errata.get(j, (c.values_mm[j],))[0]), j) for j, v in pairs]
        worst, jw, _ = max(diffs)
        worst_corr = max(corrected)[0]
        if worst_corr <= 0.0015:
            s = (f"`{c.counterpart}` reproduces the paper's column “{c.label}” to the printed "
                 f"precision (largest difference {worst:.3f} mm, {worst_corr:.4f} mm after the errata)")
        else:
            rel = max(abs(v - c.values_mm[j]) / c.values_mm[j] for j, v in pairs)
            s = (f"`{c.counterpart}` differs from the paper's column “{c.label}” by up to "
                 f"{worst:.3f} mm (at {table.angles_deg[jw]:g}°; up to {100 * rel:.0f} % relative)")
        if c.remark:
            s += f"; note: {c.remark}"
        sentences.append(s + ".")
    # Every model against the paper's reference column (its simulation, the first column).
    ref = table.columns[0]
    against = []
    for name in with_results(study):
        rel = [(ours(study, name, k) - ref.values_mm[j]) / ref.values_mm[j]
               for j, k in sorted(idx.items()) if ours(study, name, k) is not None]
        if rel:
            against.append((float(np.mean(rel)), float(min(rel)), float(max(rel)), name))
    if against:
        parts = [f"`{n}` {100 * lo:+.0f} … {100 * hi:+.0f} % (mean {100 * mean:+.0f} %)"
                 for mean, lo, hi, n in sorted(against, key=lambda t: -abs(t[0]))[::-1]]
        sentences.append(f"Against the paper's column “{ref.label}” (ours − printed, relative, over "
                         f"the common angles): " + "; ".join(parts) + ".")
    return sentences


# --- several designs ------------------------------------------------------------------------
def _signed_pct(x: float) -> str:
    return f"{100 * x:+.1f} %"


def _pair_clause(model: str, case, base) -> str:
    """How one model's answer for a design differs from the same model's for the first one."""
    parts = [f"needs {case.wire_tension:.3f} N ({_signed_pct(case.wire_tension / base.wire_tension - 1)})"
             if base.wire_tension > 0 else f"needs {case.wire_tension:.3f} N"]
    if base.wire_shortening > 0:
        parts.append(f"shortens the wire by {_mm(case.wire_shortening)} "
                     f"({_signed_pct(case.wire_shortening / base.wire_shortening - 1)})")
    parts.append(f"puts the tip {_mm(float(np.linalg.norm(case.tip_position - base.tip_position)))} from the "
                 "first design's")
    return f"`{model}` " + ", ".join(parts)


def _ordering_sentence(ratios: dict[str, float], what: str, design: str, base: str) -> str:
    """Do the models agree on which design needs more (ratio > 1) of ``what``?"""
    more = [m for m, r in ratios.items() if r > 1.0]
    less = [m for m, r in ratios.items() if r < 1.0]
    if len(ratios) < 2:
        return ""
    if not less or not more:
        side = "more" if more else "less"
        return f"Every model with results agrees that `{design}` needs {side} {what} than `{base}`."
    return (f"The models disagree on whether `{design}` needs more {what} than `{base}`: more for "
            + ", ".join(f"`{m}`" for m in more) + "; less for " + ", ".join(f"`{m}`" for m in less) + ".")


def design_discussion(comparison: Comparison) -> list[str]:
    """Paragraphs comparing each design with the first one, model by model, at the largest
    angle, against the closed forms' ratios (verified results only)."""
    top = int(np.argmax(comparison.angles))
    angle = float(comparison.angles[top])
    if angle == 0.0:
        return ["Only the straight, unloaded catheter (0°) was asked for: there is nothing to compare "
                "between the designs."]
    base = comparison.studies[0]
    w = comparison.wire
    out: list[str] = []
    for study in comparison.studies[1:]:
        clauses, missing = [], []
        tension_ratio: dict[str, float] = {}
        shortening_ratio: dict[str, float] = {}
        for m in comparison.model_names:
            case, ref = study.result(m, top), base.result(m, top)
            if not (case.usable and ref.usable):
                bad = [(d, c) for d, c in ((study.design, case), (base.design, ref)) if not c.usable]
                missing.append(f"`{m}` (" + "; ".join(f"`{d}`: {c.status}" for d, c in bad) + ")")
                continue
            clauses.append(_pair_clause(m, case, ref))
            if ref.wire_tension > 0:
                tension_ratio[m] = case.wire_tension / ref.wire_tension
            if ref.wire_shortening > 0:
                shortening_ratio[m] = case.wire_shortening / ref.wire_shortening
        head = f"`{study.design}` against `{base.design}` at {angle / DEG:g}°"
        if not clauses:
            out.append(f"{head}: no model has a verified result in both designs"
                       + (f" ({', '.join(missing)})." if missing else "."))
            continue
        text = f"{head}: " + "; ".join(clauses) + "."
        if missing:
            text += " Not compared (no verified result in both): " + ", ".join(missing) + "."
        out.append(text)
        # The closed forms' ratios: the linear beam law theta EI / (r L_flex) for the tension and
        # eq. (5)'s r theta for the shortening (both at the same angle, so theta cancels).
        beam = float(study.catheter.tension_per_degree[w] / base.catheter.tension_per_degree[w])
        arc = float(study.catheter.wire_radii[w] / base.catheter.wire_radii[w])
        sentences = [f"At the same tip angle the linear beam law θ·EI/(r·L_flex) predicts a tension ratio "
                     f"`{study.design}`/`{base.design}` of {beam:.4g}, and eq. (5)'s r·θ a shortening ratio "
                     f"of {arc:.4g}."]
        for what, ratios in (("tension", tension_ratio), ("shortening", shortening_ratio)):
            if ratios:
                lo, hi = min(ratios, key=ratios.get), max(ratios, key=ratios.get)
                span = (f"{ratios[lo]:.4g} (`{lo}`) to {ratios[hi]:.4g} (`{hi}`)" if lo != hi
                        else f"{ratios[lo]:.4g} (`{lo}`)")
                sentences.append(f"The models' {what} ratios run from {span}.")
        sentences.append(_ordering_sentence(tension_ratio, "tension", study.design, base.design))
        out.append(" ".join(x for x in sentences if x))
    return out
