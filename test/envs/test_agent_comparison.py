"""envs.agent_comparison: every policy on the same placements, its files and its bad input."""

from __future__ import annotations

import numpy as np
import pytest

from social_foraging.errors import InputError
from social_foraging.envs.agent_comparison import CSV_NAME, ENTRIES, PLOT_NAME, compare_agents


def _trials(csv: str) -> dict[str, np.ndarray]:
    rows = [line.split(",") for line in csv.splitlines()[1:]]
    times: dict[str, dict[tuple[int, int], float]] = {}
    for label, e, k, t in rows:
        times.setdefault(label, {})[(int(e), int(k))] = float(t)
    return {label: np.array([[cells[(e, k)] for k in range(3)] for e in range(2)]) for label, cells in times.items()}


def test_every_policy_runs_every_placement_and_the_fixed_rule_repeats_itself(tmp_path):
    text = compare_agents("scenario_2", experiments=2, trials=3, window=2, seed=0, out=tmp_path)
    times = _trials((tmp_path / CSV_NAME).read_text())
    assert list(times) == [label for label, _, _ in ENTRIES]
    assert all(t.shape == (2, 3) and np.all(t > 0) for t in times.values())
    # greedy_closest does not learn: on one placement every trial takes the same time.
    assert np.all(times["greedy_closest"] == times["greedy_closest"][:, :1])
    assert (tmp_path / PLOT_NAME).read_bytes().startswith(b"\x89PNG")
    table = [line for line in text.splitlines() if line.startswith("| ") and "---" not in line][1:]
    assert [line.split(" | ")[0][2:] for line in table] == list(times)
    greedy = times["greedy_closest"][:, -2:].mean(axis=1).mean()
    assert f"| greedy_closest | {greedy:.1f} +- " in text      # first and last window alike


@pytest.mark.parametrize(("settings", "option"), [
    ({"experiments": 1}, "--experiments"), ({"trials": 0}, "--trials"), ({"window": 4}, "--final-window"),
    ({"scenario": "nope"}, "--scenario")])
def test_bad_settings_name_their_option_and_write_nothing(tmp_path, settings, option):
    arguments = {"scenario": "scenario_2", "experiments": 2, "trials": 3, "window": 2, "out": tmp_path / "out"}
    with pytest.raises(InputError) as caught:
        compare_agents(**{**arguments, **settings})
    assert caught.value.source == option
    assert not (tmp_path / "out").exists()
