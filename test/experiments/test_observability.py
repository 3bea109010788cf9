"""``reproduce_paper.py --observability --quick``: exits 0 and writes its table (markdown, CSV) and plot."""

from __future__ import annotations

import csv
import math

from social_foraging.cli.study import main
from social_foraging.experiments.observability import QUICK, QUICK_SCENARIOS, settings


def test_quick_observability_study_writes_its_table_and_plot(tmp_path):
    assert main(["--observability", "--quick", "--out", str(tmp_path), "--workers", "1"]) == 0
    rows = list(csv.DictReader((tmp_path / "observability.csv").read_text(encoding="utf-8").splitlines()))
    assert len(rows) == len(QUICK_SCENARIOS) * len(settings())
    for row in rows:
        assert int(row["experiments"]) == QUICK.experiments
        social, non_social = float(row["social_completion_s"]), float(row["non_social_completion_s"])
        assert social > 0 and non_social > 0
        assert math.isclose(float(row["social_benefit_s"]), social - non_social, rel_tol=1e-9, abs_tol=1e-9)
    markdown = (tmp_path / "observability.md").read_text(encoding="utf-8")
    assert markdown.count("\n| scenario_2 |") == len(settings())
    assert (tmp_path / "observability.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
