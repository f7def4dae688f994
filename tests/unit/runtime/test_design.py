"""A study design: a balanced Latin square of the conditions, and the trials it gives each person."""

from __future__ import annotations

from collections import Counter
from itertools import pairwise

import pytest

from runtime.config import ConfigError, load_config_text
from runtime.design import balanced_latin_square, condition_order


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 6])
def test_every_condition_in_every_position_and_after_every_other_equally_often(n: int) -> None:
    rows = balanced_latin_square(n)
    assert len(rows) == (n if n % 2 == 0 else 2 * n)
    for row in rows:
        assert sorted(row) == list(range(n))
    for position in range(n):
        assert Counter(row[position] for row in rows) == {c: len(rows) // n for c in range(n)}
    follows = Counter(pair for row in rows for pair in pairwise(row))
    if n > 1:
        assert set(follows.values()) == {len(rows) // n}  # each ordered pair equally often
        assert len(follows) == n * (n - 1)


def test_condition_order_cycles_through_the_rows() -> None:
    conditions = ["off", "obey", "rebel", "random"]
    orders = [condition_order(conditions, k) for k in range(8)]
    assert orders[0] == ["off", "obey", "random", "rebel"]
    assert orders[4] == orders[0] and len({tuple(o) for o in orders}) == 4
    assert condition_order(conditions, 3, latin_square=False) == conditions


STUDY = """\
session: {participant: P03}
robot:
  assist: {policy: obey}
design:
  participants: [P01, P02, P03, P04]
  trials_per_condition: 2
roles:
  {recorder: , game: , optitrack: , eyetracker: , handle: , fusion: , participant: , predictor: , assist: }
"""


def test_a_design_gives_the_participant_their_row_of_trials() -> None:
    config = load_config_text(STUDY, "study.yaml")
    trials = config.session.trials
    assert [t.name for t in trials] == [
        "practice",
        "rebel1",
        "rebel2",
        "random1",
        "random2",
        "obey1",
        "obey2",
        "off1",
        "off2",
    ]
    assert trials[0].practice and config.condition(0) == "off"
    assert [config.condition(i) for i in range(len(trials))][1:3] == ["rebel", "rebel"]
    assert len({t.seed for t in trials}) == len(trials)
    assert config.recording_extra(1) == {"condition": "rebel"}
    # the resolved config (what the launcher hands the roles) keeps the same trials
    from runtime.config import load_config_json

    assert load_config_json(config.to_json()).session.trials == trials


def test_a_participant_outside_the_design_is_named_with_the_allowed_ones() -> None:
    with pytest.raises(ConfigError) as err:
        load_config_text(STUDY.replace("P03", "P09", 1), "study.yaml")
    text = str(err.value)
    assert "study.yaml:5" in text and "session.participant" in text
    assert "'P09'" in text and "'P01', 'P02', 'P03', 'P04'" in text


def test_assistance_needs_its_roles() -> None:
    text = "robot:\n  assist: {policy: rebel}\n"
    with pytest.raises(ConfigError) as err:
        load_config_text(text, "a.yaml")
    assert "a.yaml:2" in str(err.value) and "roles.predictor" in str(err.value)
    with pytest.raises(ConfigError, match="allowed: 'off', 'obey', 'rebel', 'random'"):
        load_config_text("robot:\n  assist: {policy: sometimes}\n", "b.yaml")


def test_a_session_without_assistance_resolves_as_before() -> None:
    plain = load_config_text("{}", "<none>")
    off = load_config_text("robot:\n  assist: {policy: off}\n", "<off>")
    assert "assist" not in plain.to_json() and "condition" not in plain.to_json()
    assert not off.assisted and plain.recording_extra(0) == {}
    assert off.recording_extra(0) == {"condition": "off"}
