import numpy as np
import pytest

from repro.algo.fitness import scaled_fitness, unscaled_fitness
from repro.config import FitnessConfig

PAPER = FitnessConfig(divisor=5.0, raw_decimals=-1)


def test_equation_2_by_hand():
    light = np.array([[1.0] * 5, [0.0] * 5])  # 5 sensors off by 1 at one of T = 2 steps
    assert unscaled_fitness(light, np.zeros(5), config=PAPER) == pytest.approx(1 / 1.5)
    code = FitnessConfig(divisor=6.0, raw_decimals=-1)
    assert unscaled_fitness(light, np.zeros(5), config=code) == pytest.approx(1 / (1 + 5 / 12))
    assert unscaled_fitness(np.full((7, 5), 0.3), np.full(5, 0.3), config=PAPER) == 1.0


def test_truncation_of_raw():
    light = np.zeros((3, 5))
    light[0] = 1.0  # raw = 5 / (5 * 3) = 1/3
    assert unscaled_fitness(light, np.zeros(5), config=PAPER) == pytest.approx(0.75, abs=1e-15)
    six = FitnessConfig(divisor=5.0, raw_decimals=6)
    assert unscaled_fitness(light, np.zeros(5), config=six) == 1 / 1.333333
    zero = FitnessConfig(divisor=5.0, raw_decimals=0)
    assert unscaled_fitness(light, np.zeros(5), config=zero) == 1.0


def test_bad_input():
    with pytest.raises(ValueError, match="T x 5"):
        unscaled_fitness(np.zeros((3, 6)), np.zeros(5), config=PAPER)
    with pytest.raises(ValueError, match="goal_light"):
        unscaled_fitness(np.zeros((3, 5)), np.zeros(4), config=PAPER)
    with pytest.raises(ValueError, match="NaN"):
        unscaled_fitness(np.full((3, 5), np.nan), np.zeros(5), config=PAPER)


def test_scaled_fitness_is_elementwise():
    out = scaled_fitness(np.array([0.5, 0.8]), np.array([0.5, 1.0]))
    assert out.tolist() == [0.25, 0.8]
    assert scaled_fitness(np.array([0.5, 0.8]), 0.5).tolist() == [0.25, 0.4]
    with pytest.raises(ValueError, match="same shape"):
        scaled_fitness(np.ones(3), np.ones(2))
