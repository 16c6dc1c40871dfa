"""What differs between the episodes of an experiment beyond the sensor noise: start pose
jitter, start joint-angle noise, servo speed and gain, the feet's friction, the touch
switches' thresholds (config `randomization`). Each quantity draws from its own stream of the
episode's seed (`hexgait.gait.sensors.Stream`), so adding one shifts no other draw."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hexgait.config import RandomizationConfig
from hexgait.gait.sensors import Stream, episode_rng
from hexgait.names import JOINTS, LEGS

#: A relative spread's standard normal is cut here, so a factor never runs away.
Z_CUT = 3.0


@dataclass(frozen=True)
class EpisodeVariation:
    """One episode's draws; `nominal()` changes nothing."""

    start_offset_m: np.ndarray  # (2,) x, y
    heading_offset_rad: float
    joint_noise_rad: np.ndarray  # (12,) names.JOINTS order
    servo_speed_factor: np.ndarray  # (12,)
    servo_gain_factor: np.ndarray  # (12,)
    friction_factor: float
    touch_threshold_factor: np.ndarray  # (6,) names.LEGS order

    @classmethod
    def nominal(cls) -> EpisodeVariation:
        return cls(np.zeros(2), 0.0, np.zeros(len(JOINTS)), np.ones(len(JOINTS)),
                   np.ones(len(JOINTS)), 1.0, np.ones(len(LEGS)))

    @classmethod
    def draw(cls, seed: int | tuple[int, ...], r: RandomizationConfig) -> EpisodeVariation:
        def normal(stream: Stream, size: int) -> np.ndarray:
            return episode_rng(seed, stream).standard_normal(size)

        def factor(stream: Stream, spread: float, size: int) -> np.ndarray:
            return np.exp(spread * np.clip(normal(stream, size), -Z_CUT, Z_CUT))

        start = normal(Stream.START, 3)
        return cls(
            start_offset_m=r.start_position_m * start[:2],
            heading_offset_rad=float(np.radians(r.start_heading_deg) * start[2]),
            joint_noise_rad=np.radians(r.joint_angle_deg) * normal(Stream.JOINTS, len(JOINTS)),
            servo_speed_factor=factor(Stream.SERVO_SPEED, r.servo_speed_spread, len(JOINTS)),
            servo_gain_factor=factor(Stream.SERVO_GAIN, r.servo_gain_spread, len(JOINTS)),
            friction_factor=float(factor(Stream.FRICTION, r.friction_spread, 1)[0]),
            touch_threshold_factor=factor(Stream.TOUCH_THRESHOLD, r.touch_threshold_spread,
                                          len(LEGS)),
        )

    def as_dict(self) -> dict[str, object]:
        """Rounded values for a manifest or a table."""
        return {"start_dx_m": round(float(self.start_offset_m[0]), 5),
                "start_dy_m": round(float(self.start_offset_m[1]), 5),
                "heading_offset_deg": round(float(np.degrees(self.heading_offset_rad)), 4),
                "joint_noise_deg_rms": round(float(np.degrees(
                    np.sqrt(np.mean(self.joint_noise_rad ** 2)))), 4),
                "servo_speed_factor_mean": round(float(self.servo_speed_factor.mean()), 5),
                "servo_gain_factor_mean": round(float(self.servo_gain_factor.mean()), 5),
                "friction_factor": round(self.friction_factor, 5),
                "touch_threshold_factor_mean": round(float(self.touch_threshold_factor.mean()),
                                                     5)}
