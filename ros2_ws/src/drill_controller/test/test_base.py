import math

import numpy as np
import pytest

from drill_controller.base import Command, ConfigError, Measurement, TorqueLimits, torque_source
from drill_controller.constant import ConstantTorque
from drill_controller.registry import LAWS, make_law


def meas(t=0.0, w=(2.0, 1.5, 1.0, 0.5), a=(0.3, 0.2, 0.1, 0.0), applied=0.0):
    return Measurement(t, np.array(a, float), np.array(w, float), applied)


def test_measurement_maps_to_paper_state():
    m = meas()
    assert (m.table_speed, m.pipe_speed, m.bit_speed) == (2.0, 1.5, 0.5)
    assert m.table_twist == pytest.approx(0.1)


@pytest.mark.parametrize("law", sorted(LAWS))
@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_non_finite_measurement_holds_last_torque(law, bad):
    c = make_law(law)
    c.reset(meas(0.0, applied=3300.0))
    first = c.update(meas(0.01))
    held = c.update(meas(0.02, w=(bad, 1.5, 1.0, 0.5)))
    assert held.input_rejected and held.torque == first.torque
    again = c.update(meas(0.03))
    assert math.isfinite(again.torque) and not again.input_rejected


def test_limits_saturate_and_rate_limit():
    c = ConstantTorque(torque=10000.0, limits=TorqueLimits(max_torque=5000.0, max_rate=1000.0))
    c.reset(meas(0.0, applied=0.0))
    assert c.update(meas(0.5)).torque == pytest.approx(500.0)  # 1000 N m/s * 0.5 s
    assert c.update(meas(10.0)).torque == 5000.0


@pytest.mark.parametrize("kwargs,match", [
    ({"max_torque": 1.0, "min_torque": 2.0}, "min_torque"),
    ({"max_rate": 0.0}, "max_rate must be > 0"),
    ({"max_torque": math.nan}, "max_torque must be a number"),
])
def test_limits_validation(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        TorqueLimits(**kwargs)


def test_torque_source_adapter_returns_diagnostics():
    src = torque_source(make_law("smc2"))
    u, diag = src(0.0, np.zeros(4), np.zeros(4))
    assert math.isfinite(u) and set(diag) == set(Command(0.0).diagnostics())


def test_retune_takes_the_gains_and_keeps_the_integrals():
    law = make_law("smc3")
    m = Measurement(0.0, np.zeros(4), np.array([2.0, 1.5, 1.0, 0.5]), 3000.0)
    law.reset(m)
    for k in range(1, 50):
        law.update(Measurement(0.01 * k, np.zeros(4), np.array([2.0, 1.5, 1.0, 0.5]), 3000.0))
    integral = law.surface_integrals
    law.retune(make_law("smc3", {"surface_gain": 0.5}))
    assert law.surface_gain == 0.5 and law.surface_integrals == integral and integral[0] != 0.0
    with pytest.raises(ConfigError, match="cannot retune"):
        law.retune(make_law("smc1"))
