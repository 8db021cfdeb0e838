from __future__ import annotations

from pathlib import Path

import pytest

import activecath as ac

DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="session", autouse=True)
def _private_cache_dir(tmp_path_factory):
    """The tests' caches (the IK's start tables) go to a temporary folder, not the user's."""
    from activecath.kinematics._ik_seeds import CACHE_ENV

    with pytest.MonkeyPatch.context() as mp:
        mp.setenv(CACHE_ENV, str(tmp_path_factory.mktemp("activecath-cache")))
        yield


@pytest.fixture(scope="session")
def liu2020() -> ac.Catheter:
    return ac.load_design("liu2020")


@pytest.fixture(scope="session")
def two_section() -> ac.Catheter:
    return ac.load_design("two_section")



@pytest.fixture(scope="session")
def table2() -> dict:
    """Table II of the paper in the layout the model tests read, from its one copy: the package
    data ``activecath/designs/liu2020_table2.json`` (source and errata there)."""
    from activecath.studies.report.paper import LIU2020_TABLE_II

    columns = {c.short: c for c in LIU2020_TABLE_II.columns}
    return {
        "source": LIU2020_TABLE_II.source,
        "angle_deg": list(LIU2020_TABLE_II.angles_deg),
        "simulation_mm": list(columns["simulation"].values_mm),
        "large_deflection_mm": list(columns["large_deflection"].values_mm),
        "circular_arc_mm": list(columns["circular_arc"].values_mm),
        "circular_arc_typo_index": next(iter(columns["circular_arc"].errata)),
    }
