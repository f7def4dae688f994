"""Who the simulated participants are: a population of traits, and one person's drawn values.

A profile (YAML) gives, for each trait, either a fixed number or a population distribution
``{mean, sd, min, max}`` (normal, clipped). :meth:`Population.draw` draws one person; that
person's episodes then vary around their own values. Loading is ``yaml.safe_load`` followed by the
typed constructor, so an unknown section or key is an error that names the file and key path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from devices.simulated import TrackerFaults

PROFILES_DIR = Path(__file__).parent / "profiles"


class ParticipantError(Exception):
    """Base of every error of the simulated participant."""


class ProfileError(ParticipantError):
    """A behaviour profile that cannot be loaded; the message names the file and key."""


def _trait(section: str, doc: str) -> Any:
    return field(metadata={"section": section, "doc": doc})


def _optional(section: str, doc: str) -> Any:
    """A trait a profile may leave out: 0, the mechanism is off (docs/participant-model.md)."""
    return field(default=0.0, metadata={"section": section, "doc": doc})


@dataclass(frozen=True)
class ParticipantParams:
    """One person's drawn traits (seconds ``_s``, milliseconds ``_ms``, probabilities ``p_``)."""

    # episodes: the paper's pick / place durations, the gripper's 1.3 s included
    pick_mean_s: float = _trait("episodes", "this person's mean pick episode")
    pick_sd_s: float = _trait("episodes", "SD of this person's pick episodes")
    pick_min_s: float = _trait("episodes", "shortest pick episode")
    place_mean_s: float = _trait("episodes", "this person's mean place episode")
    place_sd_s: float = _trait("episodes", "SD of this person's place episodes")
    place_min_s: float = _trait("episodes", "shortest place episode")
    retry_mean_s: float = _trait("episodes", "mean time to re-aim after a pick that failed")
    gripper_s: float = _trait("episodes", "how long the person waits for the gripper")
    # gaze
    fixation_median_ms: float = _trait("gaze", "median fixation duration")
    fixation_sigma: float = _trait("gaze", "log-SD of fixation durations")
    fixation_min_ms: float = _trait("gaze", "shortest fixation")
    saccade_intercept_ms: float = _trait("gaze", "saccade duration at 0 deg")
    saccade_slope_ms_per_deg: float = _trait("gaze", "saccade duration per degree")
    fixation_jitter: float = _trait("gaze", "SD of a fixation's landing point, in object sizes")
    pick_look_median_s: float = _trait("gaze", "final look on the stock piece before the trigger")
    pick_look_sigma: float = _trait("gaze", "log-SD of that look")
    pick_look_min_s: float = _trait("gaze", "shortest final look before a pick")
    pick_look_max_s: float = _trait("gaze", "longest final look before a pick")
    place_look_median_s: float = _trait("gaze", "final look on the cell before the release")
    place_look_sigma: float = _trait("gaze", "log-SD of that look")
    place_look_min_s: float = _trait("gaze", "shortest final look before a place")
    place_look_max_s: float = _trait("gaze", "longest final look before a place")
    after_pick_mean_s: float = _trait("gaze", "trigger pull to leaving the stock piece")
    after_pick_sd_s: float = _trait("gaze", "SD of that delay")
    after_place_mean_s: float = _trait("gaze", "trigger release to leaving the cell")
    after_place_sd_s: float = _trait("gaze", "SD of that delay")
    p_planning: float = _trait("gaze", "picks with back-and-forth glances stock piece <-> cell")
    p_early_target: float = _trait("gaze", "picks with an early glance at the chosen piece")
    competitor_min: float = _trait("gaze", "fewest competitor glances in an episode")
    competitor_max: float = _trait("gaze", "most competitor glances in an episode")
    p_no_look: float = _trait("gaze", "episodes without any look at the target")
    p_trending: float = _trait("gaze", "places with a trending choice between candidate cells")
    # hand
    reach_base_s: float = _trait("hand", "Fitts intercept of a reach")
    reach_s_per_bit: float = _trait("hand", "Fitts slope of a reach")
    reach_min_s: float = _trait("hand", "fastest reach")
    arrive_lead_min_s: float = _trait("hand", "tip arrives at least this long before the trigger")
    arrive_lead_max_s: float = _trait("hand", "and at most this long")
    aim_sd_mm: float = _trait("hand", "SD of where the tip comes to rest, per axis")
    hover_z_mm: float = _trait("hand", "tip distance from the screen while working")
    hand_reaction_s: float = _trait("hand", "gripper done to the hand moving")
    rotate_first_s: float = _trait("hand", "piece held to the first rotate press")
    rotate_interval_min_s: float = _trait("hand", "shortest time between rotate presses")
    rotate_interval_max_s: float = _trait("hand", "longest time between rotate presses")
    # errors
    p_wrong_orientation: float = _trait("errors", "places released in a wrong orientation")
    p_extra_rotation: float = _trait("errors", "places where the person turns one too far and goes round")
    # eye_tracker: the tracker's faults while this person is tracked
    offset_deg: float = _trait("eye_tracker", "median per-trial calibration offset")
    noise_deg_rms: float = _trait("eye_tracker", "sample-to-sample noise")
    blink_per_min: float = _trait("eye_tracker", "blink rate")
    blink_min_ms: float = _trait("eye_tracker", "shortest blink")
    blink_max_ms: float = _trait("eye_tracker", "longest blink")
    loss_per_min: float = _trait("eye_tracker", "short tracking losses per minute")
    loss_median_ms: float = _trait("eye_tracker", "median short loss")
    loss_min_ms: float = _trait("eye_tracker", "shortest short loss")
    loss_max_ms: float = _trait("eye_tracker", "longest short loss")
    long_loss_every_min_s: float = _trait("eye_tracker", "head out of the box: shortest interval")
    long_loss_every_max_s: float = _trait("eye_tracker", "head out of the box: longest interval")
    long_loss_median_s: float = _trait("eye_tracker", "median time the head stays out")
    # what real gaze shows and the first profile lacked (issue 15; each is off at 0)
    p_leave_before_pick: float = _optional("gaze", "picks whose gaze leaves the piece before the trigger")
    leave_before_pick_median_s: float = _optional("gaze", "how long before the trigger it leaves (median)")
    p_late_revisit: float = _optional("gaze", "final looks interrupted by a glance at the closest competitor")
    search_fixations_mean: float = _optional("gaze", "extra search fixations on distractors per episode")
    p_undershoot: float = _optional("gaze", "saccades that fall short and are corrected")
    p_late_choice: float = _optional("gaze", "places chosen after scanning the matching cells")
    offset_gradient_deg: float = _optional("eye_tracker", "extra offset from the screen's centre to its edge")
    drift_deg_per_min: float = _optional("eye_tracker", "random-walk drift of the offset within a trial")
    reach_loss_speed_mm_s: float = _optional("eye_tracker", "robot speed above which the eyes are lost")

    def tracker_faults(self) -> TrackerFaults:
        """The eye tracker's fault model for this person."""
        names = {f.name for f in fields(TrackerFaults)}
        return TrackerFaults(**{n: getattr(self, n) for n in names})


TRAITS: dict[str, str] = {f.name: f.metadata["section"] for f in fields(ParticipantParams)}
#: Traits a profile may leave out, with the value they then take (the mechanism off).
OPTIONAL: dict[str, float] = {
    f.name: float(f.default) for f in fields(ParticipantParams) if isinstance(f.default, float)
}
SECTIONS: tuple[str, ...] = tuple(dict.fromkeys(TRAITS.values()))


@dataclass(frozen=True)
class Dist:
    """A trait's spread over people: normal(mean, sd) clipped to [min, max]."""

    mean: float
    sd: float = 0.0
    min: float = -math.inf
    max: float = math.inf

    def __post_init__(self) -> None:
        if not (self.sd >= 0 and self.min <= self.mean <= self.max):
            raise ValueError(f"need sd >= 0 and min <= mean <= max, got {self}")

    def draw(self, rng: np.random.Generator) -> float:
        z = float(rng.standard_normal())  # drawn even when sd is 0, so traits keep their streams
        return min(self.max, max(self.min, self.mean + self.sd * z))


@dataclass(frozen=True)
class Population:
    """Every trait's distribution over people, from a profile."""

    traits: dict[str, Dist]
    source: str = "<dict>"

    def __post_init__(self) -> None:
        for name, value in OPTIONAL.items():
            self.traits.setdefault(name, Dist(value))
        missing = sorted(set(TRAITS) - set(self.traits))
        unknown = sorted(set(self.traits) - set(TRAITS))
        if missing or unknown:
            raise ProfileError(f"{self.source}: missing traits {missing}, unknown traits {unknown}")

    @classmethod
    def from_dict(cls, data: Any, source: str = "<dict>") -> Population:
        """Build from ``{section: {trait: number | {mean, sd, min, max}}}``."""
        if not isinstance(data, dict):
            raise ProfileError(f"{source}: expected a mapping of sections {list(SECTIONS)}")
        traits: dict[str, Dist] = {}
        for section, entries in data.items():
            if section not in SECTIONS:
                raise ProfileError(f"{source}: unknown section {section!r}, expected one of {list(SECTIONS)}")
            if not isinstance(entries, dict):
                raise ProfileError(f"{source}: {section}: expected a mapping of traits")
            for name, spec in entries.items():
                if TRAITS.get(name) != section:
                    valid = [n for n, s in TRAITS.items() if s == section]
                    raise ProfileError(f"{source}: {section}.{name}: unknown trait, expected one of {valid}")
                traits[name] = _dist(spec, f"{source}: {section}.{name}")
        return cls(traits, source)

    @classmethod
    def from_yaml(cls, path: str | Path) -> Population:
        """Load a profile file (``yaml.safe_load``, then :meth:`from_dict`). A profile may start
        from another: ``extends: default`` (a bundled name or a path) takes every trait of that
        profile, and the file's own sections then set the traits they name."""
        path = Path(path)
        return cls.from_dict(_resolved(path), str(path))

    @classmethod
    def named(cls, name_or_path: str) -> Population:
        """A bundled profile by name (``default``) or a YAML file path."""
        bundled = PROFILES_DIR / f"{name_or_path}.yaml"
        if bundled.is_file():
            return cls.from_yaml(bundled)
        if Path(name_or_path).is_file():
            return cls.from_yaml(name_or_path)
        names = sorted(p.stem for p in PROFILES_DIR.glob("*.yaml"))
        raise ProfileError(f"profile {name_or_path!r}: neither a bundled profile {names} nor a file")

    def draw_for(self, seed: int) -> ParticipantParams:
        """The person of participant seed ``seed`` (the same seed always gives the same person)."""
        return self.draw(np.random.default_rng([seed, 0x5EED]))

    def draw(self, rng: np.random.Generator) -> ParticipantParams:
        """One person: every trait drawn from its distribution (in declaration order)."""
        return ParticipantParams(**{name: self.traits[name].draw(rng) for name in TRAITS})


def _resolved(path: Path, seen: tuple[Path, ...] = ()) -> Any:
    """The profile at ``path`` with its ``extends`` chain merged in (sections key by key)."""
    data = _read(path)
    if not (isinstance(data, dict) and "extends" in data):
        return data
    data = dict(data)
    base_name = data.pop("extends")
    if not isinstance(base_name, str):
        raise ProfileError(f"{path}: extends: expected a profile name or path, got {base_name!r}")
    base_path = _profile_path(base_name, path.parent)
    if base_path.resolve() in seen or len(seen) > 8:
        raise ProfileError(f"{path}: extends {base_name!r}: a profile cannot extend itself")
    base = _resolved(base_path, (*seen, path.resolve()))
    if not isinstance(base, dict):
        raise ProfileError(f"{path}: extends {base_name!r}: not a mapping of sections")
    merged = {k: dict(v) if isinstance(v, dict) else v for k, v in base.items()}
    for section, entries in data.items():
        if isinstance(entries, dict) and isinstance(merged.get(section), dict):
            merged[section].update(entries)
        else:
            merged[section] = entries
    return merged


def _read(path: Path) -> Any:
    try:
        return yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as err:
        raise ProfileError(f"{path}: cannot read profile: {err}") from err


def _profile_path(name_or_path: str, beside: Path) -> Path:
    """A bundled profile by name, else a path (relative to the profile that names it)."""
    bundled = PROFILES_DIR / f"{name_or_path}.yaml"
    if bundled.is_file():
        return bundled
    path = Path(name_or_path)
    return path if path.is_absolute() else beside / path


def _dist(spec: Any, where: str) -> Dist:
    if isinstance(spec, bool):
        raise ProfileError(f"{where}: expected a number or {{mean, sd, min, max}}, got {spec!r}")
    if isinstance(spec, int | float):
        return Dist(float(spec))
    if not isinstance(spec, dict):
        raise ProfileError(f"{where}: expected a number or {{mean, sd, min, max}}, got {spec!r}")
    unknown = sorted(set(spec) - {"mean", "sd", "min", "max"})
    if unknown or "mean" not in spec:
        raise ProfileError(f"{where}: keys {sorted(spec)}: need 'mean', may have 'sd', 'min', 'max'")
    try:
        return Dist(**{k: float(v) for k, v in spec.items()})
    except (TypeError, ValueError) as err:
        raise ProfileError(f"{where}: {err}") from err
