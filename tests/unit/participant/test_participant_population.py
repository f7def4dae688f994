"""Behaviour profiles: loading, validation, drawing people."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from devices.participant.model import load_population
from devices.participant.population import PROFILES_DIR, TRAITS, Dist, Population, ProfileError
from devices.simulated import TrackerFaults


def default_dict() -> dict[str, dict[str, object]]:
    data: dict[str, dict[str, object]] = yaml.safe_load((PROFILES_DIR / "default.yaml").read_text())
    return data


def test_default_profile_loads_and_covers_every_trait() -> None:
    population = load_population("default")
    assert set(population.traits) == set(TRAITS)
    assert population.traits["pick_mean_s"].mean == pytest.approx(3.61)


def test_people_differ_and_the_same_seed_gives_the_same_person() -> None:
    population = Population.named("default")
    a, b, c = population.draw_for(1), population.draw_for(1), population.draw_for(2)
    assert a == b and a != c
    people = [population.draw(np.random.default_rng(k)) for k in range(16)]
    assert len({p.fixation_median_ms for p in people}) == 16
    for p in people:
        assert 200 <= p.fixation_median_ms <= 300
        assert 0.05 <= p.p_no_look <= 0.10
        assert isinstance(p.tracker_faults(), TrackerFaults)


def test_unknown_key_names_the_file_and_the_valid_keys(tmp_path: Path) -> None:
    data = default_dict()
    data["gaze"]["fixation_mean_ms"] = 250
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    expected = r"bad\.yaml: gaze\.fixation_mean_ms: unknown trait.*fixation_median_ms"
    with pytest.raises(ProfileError, match=expected):
        Population.from_yaml(path)


def test_unknown_section_missing_trait_and_bad_spec_are_errors() -> None:
    data = default_dict()
    data["mood"] = {"happy": 1}
    with pytest.raises(ProfileError, match="unknown section 'mood'"):
        Population.from_dict(data)
    data = default_dict()
    del data["hand"]["aim_sd_mm"]
    with pytest.raises(ProfileError, match="missing traits \\['aim_sd_mm'\\]"):
        Population.from_dict(data)
    data = default_dict()
    data["hand"]["aim_sd_mm"] = {"mean": 5, "spread": 1}
    with pytest.raises(ProfileError, match=r"hand\.aim_sd_mm"):
        Population.from_dict(data)
    data["hand"]["aim_sd_mm"] = {"mean": 5, "min": 6}
    with pytest.raises(ProfileError, match="min <= mean <= max"):
        Population.from_dict(data)


def test_a_wrong_profile_name_lists_the_bundled_ones() -> None:
    with pytest.raises(ProfileError, match=r"\['default', 'people'\]"):
        Population.named("no-such-profile")


def test_dist_clips_to_its_bounds() -> None:
    d = Dist(mean=1.0, sd=10.0, min=0.5, max=1.5)
    rng = np.random.default_rng(0)
    values = [d.draw(rng) for _ in range(200)]
    assert min(values) == 0.5 and max(values) == 1.5


def test_a_profile_extends_another_and_sets_what_it_names(tmp_path: Path) -> None:
    people = Population.named("people")
    default = Population.named("default")
    assert people.traits["pick_mean_s"] == default.traits["pick_mean_s"]
    assert people.traits["p_leave_before_pick"].mean > 0 and default.traits["p_leave_before_pick"].mean == 0
    own = tmp_path / "mine.yaml"
    own.write_text("extends: people\ngaze:\n  p_late_choice: 0.9\n")
    mine = Population.from_yaml(own)
    assert mine.traits["p_late_choice"].mean == 0.9
    assert mine.traits["p_leave_before_pick"] == people.traits["p_leave_before_pick"]
    bad = tmp_path / "bad.yaml"
    bad.write_text("extends: nowhere\n")
    with pytest.raises(ProfileError, match="nowhere"):
        Population.from_yaml(bad)
