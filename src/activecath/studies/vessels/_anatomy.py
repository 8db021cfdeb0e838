"""Published statistics of normal human coronary arteries, and what this package assumes beyond them.

Every number the synthetic generator draws comes from this table. Entries with a ``source`` are
published population statistics (mean and SD of normal subjects, as printed in the paper's
abstract); entries whose source is :data:`ASSUMED` are this package's own nominal choices where
we found no usable published distribution (segment lengths, taper, tortuosity amplitudes), named
as such in the docs and in ``activecath vessels``.

Diameters are Dodge et al.'s quantitative angiography (83 normal arteriograms, right-dominant
men unless the dominance says otherwise). Medrano-Gracia et al.'s CT atlas (300 adults) measured
the left main narrower, 3.5 ± 0.8 mm — lumen segmentation of CT and angiographic edge detection
differ; we draw every diameter from the one angiographic study so that they stay consistent with
each other, and take the left main *length* and bifurcation angle from the CT atlas, which is the
source for those.

Distributions
-------------
- Diameters and the bifurcation angle: normal, truncated at ±3 SD (and the angle at >= 10 deg),
  sampled by inverse CDF so that a seed gives the same anatomy under any scipy version. The
  truncation changes the SD by 1.4 %; :meth:`Statistic.distribution` gives the implemented law
  whose mean and SD the tests check.
- Left main length: log-normal with the published mean and SD (a normal law with 10.5 ± 5.3 mm
  would give negative lengths in 2.4 % of draws).

References
----------
Dodge, J. T. Jr., Brown, B. G., Bolson, E. L., Dodge, H. T. (1992). Lumen diameter of normal human
coronary arteries: influence of age, sex, anatomic variation, and left ventricular hypertrophy or
dilation. Circulation 86(1), 232-246. doi:10.1161/01.CIR.86.1.232
Medrano-Gracia, P., Ormiston, J., Webster, M., Beier, S., Young, A., Ellis, C., Wang, C., Smedby, Ö.,
Cowan, B. (2016). A computational atlas of normal coronary artery anatomy. EuroIntervention 12(7),
845-854. doi:10.4244/EIJV12I7A139
Zhu, H., Ding, Z., Piana, R. N., Gehrig, T. R., Friedman, M. H. (2009). Cataloguing the geometry of
the human coronary arteries: a potential tool for predicting risk of coronary artery disease.
Int. J. Cardiol. 135(1), 43-52. doi:10.1016/j.ijcard.2008.03.087
Murray, C. D. (1926). The physiological principle of minimum work applied to the angle of branching
of arteries. J. Gen. Physiol. 9(6), 835-841. doi:10.1085/jgp.9.6.835
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from ...design.units import DEG, MM

__all__ = ["ARTERIES", "ASSUMED", "REFERENCES", "STATISTICS", "ArteryPlan", "Statistic", "TortuosityModel",
           "murray_branch_angles"]

DODGE_1992 = "Dodge et al. 1992, Circulation 86(1):232, doi:10.1161/01.CIR.86.1.232"
MEDRANO_GRACIA_2016 = "Medrano-Gracia et al. 2016, EuroIntervention 12(7), doi:10.4244/EIJV12I7A139"
ZHU_2009 = "Zhu et al. 2009 (online 2008), Int J Cardiol 135(1):43, doi:10.1016/j.ijcard.2008.03.087"
MURRAY_1926 = "Murray 1926, J Gen Physiol 9(6):835, doi:10.1085/jgp.9.6.835"
ASSUMED = "assumed (activecath nominal value; no published distribution used)"

REFERENCES = (DODGE_1992, MEDRANO_GRACIA_2016, ZHU_2009, MURRAY_1926)


@dataclass(frozen=True, slots=True, kw_only=True)
class Statistic:
    """One population statistic: mean and SD (SI units) of a named anatomical quantity.

    ``law`` is how the generator draws it: ``"normal"`` (truncated at ±3 SD and to
    ``[lower, upper]``) or ``"lognormal"`` (same mean and SD).
    """

    name: str
    mean: float
    sd: float
    unit: Literal["mm", "deg"]
    source: str
    law: Literal["normal", "lognormal"] = "normal"
    lower: float = -math.inf
    upper: float = math.inf

    @property
    def scale(self) -> float:
        """SI per edge unit (mm or deg)."""
        return MM if self.unit == "mm" else DEG

    def distribution(self) -> Any:
        """The law the generator samples (a frozen scipy.stats distribution, SI units)."""
        from scipy import stats

        if self.law == "lognormal":
            sigma2 = math.log1p((self.sd / self.mean) ** 2)
            return stats.lognorm(s=math.sqrt(sigma2), scale=self.mean * math.exp(-0.5 * sigma2))
        lo = max(self.mean - 3 * self.sd, self.lower)
        hi = min(self.mean + 3 * self.sd, self.upper)
        return stats.truncnorm((lo - self.mean) / self.sd, (hi - self.mean) / self.sd, loc=self.mean, scale=self.sd)

    def sample(self, uniform: float) -> float:
        """The value at quantile ``uniform`` in (0, 1) (inverse-CDF sampling)."""
        return float(self.distribution().ppf(uniform))


def _diameter(name: str, mean_mm: float, sd_mm: float, source: str = DODGE_1992) -> Statistic:
    return Statistic(name=name, mean=mean_mm * MM, sd=sd_mm * MM, unit="mm", source=source, lower=0.5 * MM)


#: Published statistics the generator draws (keys are the generator's parameter names).
STATISTICS: dict[str, Statistic] = {
    "left_main_diameter": _diameter("left main lumen diameter", 4.5, 0.5),
    "left_main_length": Statistic(
        name="left main length", mean=10.5 * MM, sd=5.3 * MM, unit="mm", source=MEDRANO_GRACIA_2016,
        law="lognormal"),
    "bifurcation_angle": Statistic(
        name="left main bifurcation angle B (no intermediate artery)", mean=75.0 * DEG, sd=23.0 * DEG,
        unit="deg", source=MEDRANO_GRACIA_2016, lower=10.0 * DEG),
    "lad_proximal_diameter": _diameter("proximal LAD lumen diameter", 3.7, 0.4),
    "lad_distal_diameter": _diameter("distal LAD lumen diameter", 1.9, 0.4),
    "lcx_proximal_diameter": _diameter("proximal LCx lumen diameter, right-dominant", 3.4, 0.5),
    "lcx_proximal_diameter_left_dominant": _diameter("proximal LCx lumen diameter, left-dominant", 4.2, 0.6),
    "rca_proximal_diameter": _diameter("proximal RCA lumen diameter, right-dominant", 3.9, 0.6),
    "rca_proximal_diameter_left_dominant": _diameter("proximal RCA lumen diameter, left-dominant", 2.8, 0.5),
    # Not published as distributions we could use: our nominal spreads, said so.
    "rca_proximal_bend": Statistic(
        name="bend of the proximal RCA from the ostium into the AV groove", mean=45.0 * DEG, sd=15.0 * DEG,
        unit="deg", source=ASSUMED, lower=0.0),
}


@dataclass(frozen=True, slots=True, kw_only=True)
class TortuosityModel:
    """Random bends of one segment: how many per length and how sharp (all :data:`ASSUMED`).

    Each bend is a Gaussian bump of curvature (width ``width`` m, SD of the bump) turning the
    centreline by a normal angle of SD ``angle_sd`` (rad) in a random plane. The ordering of
    the amplitudes follows Zhu et al. (2009): in the LAD curvature, torsion and tortuosity are
    highest distally; in the RCA lowest in the middle segment.
    """

    bends_per_length: float  # 1/m
    angle_sd: float  # rad
    width: float  # m


@dataclass(frozen=True, slots=True, kw_only=True)
class ArteryPlan:
    """The nominal layout of one artery (all lengths and tapers :data:`ASSUMED`).

    ``segments``: (name, length m) after the left main and the bifurcation turn (lengths follow
    the AHA/SCCT landmarks: proximal LAD to the first septal/diagonal, proximal RCA to half-way
    to the acute margin, ...). ``heart_radius``: radius of the smooth curve the artery follows
    over the heart's surface (m). ``distal_ratio``: distal / proximal diameter where no
    published distal diameter exists.
    """

    segments: tuple[tuple[str, float], ...]
    heart_radius: float
    tortuosity: dict[str, TortuosityModel]
    has_left_main: bool
    distal_ratio: float | None = None


def _wiggle(per_20mm: float, angle_sd_deg: float, width_mm: float = 2.5) -> TortuosityModel:
    return TortuosityModel(bends_per_length=per_20mm / (20 * MM), angle_sd=angle_sd_deg * DEG, width=width_mm * MM)


ARTERIES: dict[str, ArteryPlan] = {
    "lad": ArteryPlan(
        segments=(("proximal", 20 * MM), ("mid", 40 * MM), ("distal", 50 * MM)),
        heart_radius=50 * MM, has_left_main=True,
        tortuosity={"proximal": _wiggle(1.0, 10.0), "mid": _wiggle(1.5, 14.0), "distal": _wiggle(2.0, 20.0)},
    ),
    "lcx": ArteryPlan(
        segments=(("proximal", 20 * MM), ("distal", 40 * MM)),
        heart_radius=35 * MM, has_left_main=True, distal_ratio=0.6,
        tortuosity={"proximal": _wiggle(1.0, 10.0), "distal": _wiggle(1.5, 14.0)},
    ),
    "rca": ArteryPlan(
        segments=(("proximal", 30 * MM), ("mid", 35 * MM), ("distal", 35 * MM)),
        heart_radius=35 * MM, has_left_main=False, distal_ratio=0.7,
        tortuosity={"proximal": _wiggle(1.0, 12.0), "mid": _wiggle(0.5, 6.0), "distal": _wiggle(1.5, 16.0)},
    ),
}


def murray_branch_angles(r1: float, r2: float) -> tuple[float, float]:
    """Minimum-work branching angles of two daughters of radii ``r1``, ``r2`` (Murray 1926), rad.

    The parent obeys Murray's cube law ``r0^3 = r1^3 + r2^3``; each daughter then deviates from
    the parent's axis by ``cos(theta1) = (r0^4 + r1^4 - r2^4) / (2 r0^2 r1^2)`` (and likewise
    for ``theta2``): the thinner daughter deviates more.

    Examples
    --------
    >>> a, b = murray_branch_angles(1.0, 1.0)
    >>> round(float(np.degrees(a + b)), 1)   # a symmetric bifurcation opens by 74.9 deg
    74.9
    """
    r0 = (r1**3 + r2**3) ** (1.0 / 3.0)
    c1 = (r0**4 + r1**4 - r2**4) / (2 * r0**2 * r1**2)
    c2 = (r0**4 + r2**4 - r1**4) / (2 * r0**2 * r2**2)
    return float(np.arccos(np.clip(c1, -1, 1))), float(np.arccos(np.clip(c2, -1, 1)))
