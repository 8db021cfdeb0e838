"""Issue 22 item 14: what the docs say about behaviour is what the code does.

Each test checks the behaviour a sentence of the docs describes (and that the sentence is the
corrected one), so that a docs claim and the code cannot drift apart unnoticed again.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

import activecath as ac
from activecath.cli import app as cli
from activecath.models.base import ModelInputError

ROOT = Path(__file__).resolve().parents[1]


def test_compliance_claims_match_the_models():
    readme = " ".join((ROOT / "README.md").read_text(encoding="utf-8").split())
    claim = re.search(r"`compliance` is exact for ([^.;]*)", readme)
    assert claim is not None and "constant_curvature" not in claim.group(1)
    act = ac.Actuation(tensions=[2.0, 0.0, 0.0])
    assert ac.get_model("cosserat", "liu2020").compliance(act).shape == (6, 6)
    with pytest.raises(ModelInputError, match="no tip compliance"):
        ac.get_model("constant_curvature", "liu2020").compliance(act)


@pytest.mark.slow
def test_design_for_writes_the_limit_keys_the_docs_name(tmp_path, capsys):
    text = " ".join((ROOT / "docs" / "vessels.md").read_text(encoding="utf-8").split())
    assert "will be written once" not in text
    assert "`elastic_strain_limit_percent` and each wire's `max_tension_n`" in text
    out = tmp_path / "d.toml"
    assert cli.main(["design-for", "lad", "--out", str(out), "--json"]) == 0
    capsys.readouterr()
    written = out.read_text(encoding="utf-8")
    assert "elastic_strain_limit_percent = " in written and "max_tension_n = " in written
    cat = ac.load_design(out)
    assert cat.backbone.material.elastic_strain_limit is not None
    assert all(w.max_tension is not None for w in cat.wires)


def test_design_for_help_states_the_sections_it_accepts(capsys):
    from activecath.studies.vessels._design_for import design_for

    with pytest.raises(SystemExit):
        cli.main(["design-for", "--help"])
    help_text = " ".join(capsys.readouterr().out.split())
    low, high = map(int, re.search(r"--sections N number of sections, (\d+)\.\.(\d+)", help_text).groups())
    assert (low, high) == (1, 12)
    with pytest.raises(ValueError, match=r"1\.\.12"):
        design_for("lad", sections=high + 1)
    with pytest.raises(ValueError, match=r"1\.\.12"):
        design_for("lad", sections=low - 1)
