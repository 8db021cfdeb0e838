"""Synthetic coronaries: deterministic, and 200 seeds reproduce the implemented statistics.

Statistics of the population test (n = 200 seeds, each quantity *measured on the generated
geometry*, not read back from the draw):

- mean: |sample mean - mu| <= 4 sigma / sqrt(n) (sigma, mu of the implemented law);
- spread: |sample SD - sigma| <= 4 SE, SE = sigma sqrt((excess kurtosis + 2) / (4 n)) (the delta
  method on the sample variance; the law's own kurtosis, so also right for the log-normal);
- shape: Kolmogorov-Smirnov against the implemented law, p > 1e-3.

A correct generator fails one of these 4-sigma bounds with probability below 1e-4 per check; the
seeds are fixed, so the test is deterministic either way.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from activecath.studies.vessels import STATISTICS, VesselError, synthetic_coronary

N_SEEDS = 200


@pytest.fixture(scope="module")
def population():
    return {a: [synthetic_coronary(a, seed=k) for k in range(N_SEEDS)] for a in ("lad", "lcx", "rca")}


MEASURES = {
    # statistic key: (artery, measurement on the vessel)
    "left_main_length": ("lad", lambda v: v.left_main_length),
    "left_main_diameter": ("lad", lambda v: 2 * float(v.radius(0.0))),
    "bifurcation_angle": ("lad", lambda v: v.bifurcation_angle),
    "lad_proximal_diameter": ("lad", lambda v: v.proximal_diameter),
    "lad_distal_diameter": ("lad", lambda v: 2 * float(v.radius(v.length))),
    "lcx_proximal_diameter": ("lcx", lambda v: v.proximal_diameter),
    "rca_proximal_diameter": ("rca", lambda v: v.proximal_diameter),
}


@pytest.mark.slow
@pytest.mark.parametrize("key", list(MEASURES))
def test_two_hundred_seeds_reproduce_mean_spread_and_law(population, key):
    artery, measure = MEASURES[key]
    x = np.array([measure(v) for v in population[artery]])
    law = STATISTICS[key].distribution()
    mu, sigma = float(law.mean()), float(law.std())
    kurtosis = float(law.stats(moments="k"))
    n = len(x)
    assert abs(x.mean() - mu) <= 4 * sigma / math.sqrt(n)
    assert abs(x.std(ddof=1) - sigma) <= 4 * sigma * math.sqrt((kurtosis + 2) / (4 * n))
    assert stats.kstest(x, law.cdf).pvalue > 1e-3


def test_the_implemented_laws_keep_the_published_numbers():
    """Published mean +- SD (Dodge 1992, Medrano-Gracia 2016) and what the truncation makes of them."""
    published = {"left_main_diameter": (4.5, 0.5), "lad_proximal_diameter": (3.7, 0.4),
                 "lad_distal_diameter": (1.9, 0.4), "rca_proximal_diameter": (3.9, 0.6),
                 "lcx_proximal_diameter": (3.4, 0.5), "lcx_proximal_diameter_left_dominant": (4.2, 0.6),
                 "rca_proximal_diameter_left_dominant": (2.8, 0.5), "left_main_length": (10.5, 5.3),
                 "bifurcation_angle": (75.0, 23.0)}
    for key, (mean, sd) in published.items():
        stat = STATISTICS[key]
        law = stat.distribution()
        assert stat.mean / stat.scale == pytest.approx(mean) and stat.sd / stat.scale == pytest.approx(sd)
        assert float(law.mean()) / stat.scale == pytest.approx(mean, abs=0.01 * sd)
        # +-3 SD truncation keeps 98.7 % of the SD (truncated normal's closed form); the log-normal keeps it all.
        kept = math.sqrt(1 - 6 * stats.norm.pdf(3) / (1 - 2 * stats.norm.cdf(-3)))
        expected = sd if stat.law == "lognormal" else sd * kept
        rel = 0.01 if key == "bifurcation_angle" else 1e-9  # the angle is also cut at 10 deg
        assert float(law.std()) / stat.scale == pytest.approx(expected, rel=rel)


def test_same_seed_same_vessel_and_lad_lcx_share_the_left_main():
    a, b = synthetic_coronary("lad", seed=7), synthetic_coronary("lad", seed=7)
    assert np.array_equal(a.points, b.points) and np.array_equal(a.radii, b.radii)
    assert not np.array_equal(a.points, synthetic_coronary("lad", seed=8).points)
    lcx = synthetic_coronary("lcx", seed=7)
    assert lcx.left_main_length == a.left_main_length
    assert float(lcx.radius(0.0)) == float(a.radius(0.0))
    assert lcx.bifurcation_angle == pytest.approx(a.bifurcation_angle, abs=2e-3)
    # The two daughters leave the common left main at the angle B between them.
    t_lad = a.tangent(a.segment("bifurcation").end)
    t_lcx = lcx.tangent(lcx.segment("bifurcation").end)
    assert math.acos(float(np.clip(t_lad @ t_lcx, -1, 1))) == pytest.approx(a.bifurcation_angle, abs=2e-3)


def test_rca_has_no_left_main_and_says_so():
    v = synthetic_coronary("rca", seed=3)
    assert v.left_main_length is None and v.bifurcation_angle is None
    assert "no left main" in v.description and not v.has_segment("left_main")


def test_mean_anatomy_is_the_published_means():
    v = synthetic_coronary("lad", seed=11, mean_anatomy=True)
    assert v.left_main_length == pytest.approx(10.5e-3)
    assert v.proximal_diameter == pytest.approx(3.7e-3, abs=1e-9)
    assert 2 * float(v.radius(v.length)) == pytest.approx(1.9e-3)
    assert math.degrees(v.bifurcation_angle) == pytest.approx(75.0, abs=0.05)
    left = synthetic_coronary("rca", seed=11, mean_anatomy=True, dominance="left")
    assert left.proximal_diameter == pytest.approx(2.8e-3)


@pytest.mark.slow
def test_segment_curvature_follows_zhu_2008(population):
    """Zhu et al.: in the LAD curvature, torsion, tortuosity are highest distally; in the RCA lowest
    mid-vessel; the LAD has higher torsion than the RCA. Population means over 200 seeds."""

    def measure(v, g, what):
        s = np.linspace(g.start, g.end, 100)
        if what == "curvature":
            return v.curvature(s).mean()
        if what == "torsion":
            return np.abs(v.torsion(s)).mean()
        return v.tortuosity(g.start, g.end)

    def mean_of(artery, segment, what):
        return float(np.mean([measure(v, v.segment(segment), what) for v in population[artery]]))

    for what in ("curvature", "torsion", "tortuosity"):
        assert mean_of("lad", "distal", what) > mean_of("lad", "mid", what) > mean_of("lad", "proximal", what)
        rca_mid = mean_of("rca", "mid", what)
        assert rca_mid < mean_of("rca", "proximal", what) and rca_mid < mean_of("rca", "distal", what)
    lad_torsion = np.mean([mean_of("lad", g, "torsion") for g in ("proximal", "mid", "distal")])
    rca_torsion = np.mean([mean_of("rca", g, "torsion") for g in ("proximal", "mid", "distal")])
    assert lad_torsion > rca_torsion


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"artery": "aorta"}, "artery must be one of lad, lcx, rca"), ({"seed": -1}, "seed must be an integer >= 0"),
     ({"seed": 1.5}, "seed must be an integer"), ({"dominance": "co"}, "dominance must be"),
     ({"spacing": 10e-3}, "spacing must be between")],
)
def test_bad_generator_arguments(kwargs, match):
    with pytest.raises(VesselError, match=match):
        synthetic_coronary(**kwargs)
