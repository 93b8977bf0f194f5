"""The committed studies stay readable: ``sacrl.report`` over each study's runs gives the
groups, seeds and numbers its committed report.json holds."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from sacrl.report import make_report

STUDIES = sorted(p.parent for p in (Path(__file__).parents[1] / "studies").glob("*/report.json"))


def test_the_studies_are_there():
    assert len(STUDIES) >= 5


@pytest.mark.parametrize("study", STUDIES, ids=[s.name for s in STUDIES])
def test_a_study_reports_as_committed(study, tmp_path):
    committed = json.loads((study / "report.json").read_text())
    made = make_report([study / "runs"], tmp_path)

    def groups(report):
        return sorted((g["group"], g["n"], g["mean"], g["iqm"], tuple(g["seeds"]))
                      for g in report["groups"])  # fmt: skip

    assert groups(made) == groups(committed)
