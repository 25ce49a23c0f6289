"""Trial-to-trial variation of the station from named physical sources (see
``TrialVariationConfig``), drawn from a trial's seed.  The same seed gives the same draw;
the draw is independent of the sensor-noise stream, which the same seed also seeds."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from drake_clamp.scenario import StationConfig, TrialVariationConfig


@dataclass(frozen=True)
class TrialDraw:
    """One trial's station: ``contact_offset_m`` (along the beam, + away from the mount),
    ``min_joint_move_rad`` (3, per joint) and ``ft_drift_per_s`` (3: F_z N/s, F_x N/s,
    T_y N m/s)."""

    contact_offset_m: float
    min_joint_move_rad: tuple[float, float, float]
    ft_drift_per_s: tuple[float, float, float]

    def as_dict(self) -> dict:
        return asdict(self)


def nominal_draw(station: StationConfig) -> TrialDraw:
    """No variation: the nominal station."""
    return TrialDraw(0.0, (station.arm.min_joint_move_rad,) * 3, (0.0, 0.0, 0.0))


def draw_trial(variation: TrialVariationConfig, station: StationConfig, seed: int) -> TrialDraw:
    """The station of trial ``seed`` (``nominal_draw`` when variation is disabled)."""
    if not variation.enabled:
        return nominal_draw(station)
    # A stream of its own: [seed, 1] never coincides with the noise generator's seed.
    rng = np.random.default_rng([int(seed), 1])
    tolerance = variation.contact_location_tolerance_m
    spread = variation.min_joint_move_spread_rad
    return TrialDraw(
        float(rng.uniform(-tolerance, tolerance)),
        tuple(float(x) for x in station.arm.min_joint_move_rad + rng.uniform(-spread, spread, 3)),
        tuple(float(x) for x in rng.normal(0.0, 1.0, 3) * np.asarray(variation.ft_drift_std_per_s)))


def trial_variation_summary(variation: TrialVariationConfig) -> dict:
    """The sources and their sizes, for reports (the ``trial_variation`` JSON key)."""
    return asdict(variation)
