"""What one physics evaluation of a controller produced: the contract between physics and algo."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# The sizes every part shares, defined here only: 11 sensors, 4 motors, 44 weights, 6 features.
N_SENSORS = 11
N_MOTORS = 4
N_WEIGHTS = N_SENSORS * N_MOTORS  # 11 sensors x 4 motors, no bias (paper 3.2)
LIGHT = np.array([0, 2, 4, 6, 8])
TOUCH = np.array([1, 3, 5, 7, 9])
COMPASS = 10
FEATURES = np.array([*LIGHT, COMPASS])  # 5 light sensors and the compass (paper 3.3.3)
N_FEATURES = len(FEATURES)


@dataclass(frozen=True, eq=False)
class Behavior:
    """The sensor series and the body's path of one evaluation.

    Attributes:
        sensors: T x 11 float64, per step the light and touch of each of the 5 parts (indices
            0, 2, 4, 6, 8 light; 1, 3, 5, 7, 9 touch) and the compass (index 10).
        xy: T x 2 float64, the main body's x, y per step.
        middle_step: the step whose readings are the user-model features (T/2).
    """

    sensors: np.ndarray
    xy: np.ndarray
    middle_step: int

    def __post_init__(self) -> None:
        sensors = np.array(self.sensors, dtype=np.float64)
        xy = np.array(self.xy, dtype=np.float64)
        if sensors.ndim != 2 or sensors.shape[1] != N_SENSORS:
            raise ValueError(f"Behavior.sensors must be T x {N_SENSORS}, got {sensors.shape}")
        if xy.shape != (sensors.shape[0], 2):
            raise ValueError(f"Behavior.xy must be {sensors.shape[0]} x 2, got {xy.shape}")
        if not 0 <= self.middle_step < sensors.shape[0]:
            raise ValueError(f"Behavior.middle_step {self.middle_step} is outside the series")
        if not (np.isfinite(sensors).all() and np.isfinite(xy).all()):
            raise ValueError("Behavior holds NaN or infinite values")
        sensors.setflags(write=False)
        xy.setflags(write=False)
        object.__setattr__(self, "sensors", sensors)
        object.__setattr__(self, "xy", xy)

    def __reduce__(self) -> tuple:
        """Pickled (to and from worker processes) through the constructor: read-only again."""
        return Behavior, (self.sensors, self.xy, self.middle_step)

    @property
    def steps(self) -> int:
        """T, the number of steps."""
        return self.sensors.shape[0]

    @property
    def x_middle(self) -> float:
        """The body's x at the middle step (what the surrogate users compare)."""
        return float(self.xy[self.middle_step, 0])

    @property
    def max_y(self) -> float:
        """The largest y the body reached."""
        return float(self.xy[:, 1].max())

    @property
    def features(self) -> np.ndarray:
        """The user-model features: 5 light sensors and the compass at the middle step."""
        return self.sensors[self.middle_step, FEATURES]

    @property
    def light(self) -> np.ndarray:
        """T x 5, the light sensors' series."""
        return self.sensors[:, LIGHT]

    def first(self, steps: int) -> Behavior:
        """The same evaluation cut to its first ``steps`` steps (the middle step kept)."""
        return Behavior(sensors=self.sensors[:steps], xy=self.xy[:steps],
                        middle_step=self.middle_step)

    def reached(self, barrier_y: float) -> bool:
        """Whether the body reached y >= ``barrier_y`` at some step (around the barrier)."""
        return self.max_y >= barrier_y

    def ended(self, barrier_y: float) -> bool:
        """Whether the body ended its evaluation at y >= ``barrier_y`` (what Table 1 counted)."""
        return bool(self.xy[-1, 1] >= barrier_y)

    def side(self, barrier_y: float) -> str:
        """``"left"``/``"right"``: the sign of x where y first reaches the line; else ``"none"``."""
        above = np.flatnonzero(self.xy[:, 1] >= barrier_y)
        if above.size == 0:
            return "none"
        return "right" if self.xy[above[0], 0] >= 0 else "left"
