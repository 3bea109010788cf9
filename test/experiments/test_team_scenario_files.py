"""experiments.team_scenario_files: the team files are written from the generator, and a changed one is found."""

from __future__ import annotations

from social_foraging.experiments.team_scenario_files import TEAM_SIZES, stale_team_files, team_yaml, write_team_files
from social_foraging.scenario_file import load_scenario


def test_written_files_load_and_a_changed_or_missing_one_is_stale(tmp_path):
    assert stale_team_files(tmp_path) == [f"team_{m}.yaml" for m in TEAM_SIZES]
    written = write_team_files(tmp_path)
    assert stale_team_files(tmp_path) == []
    assert [load_scenario(path).n_robots for path in written] == list(TEAM_SIZES)
    (tmp_path / "team_5.yaml").write_text(team_yaml(5).replace("P2", "S_P1", 1), encoding="utf-8")
    (tmp_path / "team_50.yaml").unlink()
    assert stale_team_files(tmp_path) == ["team_5.yaml", "team_50.yaml"]

