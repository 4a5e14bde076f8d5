import numpy as np
import pytest

from drill_plant.friction import PHASE_SLIP, PHASE_STICK
from drill_plant.parameters import load_parameters
from drill_plant.regimes import classify_regime, classify_regimes
from drill_plant.simulate import simulate

P = load_parameters("liu")


def test_rule_on_synthetic_histories():
    k = 100
    stuck = np.full(k, PHASE_STICK)
    slip = np.full(k, PHASE_SLIP)
    mixed = np.where(np.arange(k) % 20 < 5, PHASE_STICK, PHASE_SLIP)
    w = np.stack([np.zeros(k), np.sin(np.arange(k)) + 1, np.full(k, 2.0),
                  2 + 0.1 * np.sin(np.arange(k))], 1)
    ph = np.stack([stuck, mixed, slip, slip], 1)
    assert list(classify_regimes(w, ph)) == ["stuck", "stick_slip", "steady", "other"]


@pytest.mark.parametrize("u,regime",
                         [(1500.0, "stuck"), (3300.0, "stick_slip"), (9000.0, "steady")])
def test_simulated_regimes(u, regime):
    r = simulate(P, u, 200.0)
    tail = r.time >= 100
    assert classify_regime(r.bit_speed[tail], r.phase[tail]) == regime
