import json

import pytest

from drill_plant import modes


def test_modes_command_prints_json(capsys, tmp_path):
    assert modes.main(["vertical_3km", "--count", "3", "--plot", str(tmp_path / "m.png")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["elements"] == 300 and out["length_m"] == 3000.0 and len(out["frequencies_hz"]) == 3
    assert out["frequencies_hz"][0] == pytest.approx(0.195, abs=0.0015)
    assert 3178 < out["wave_speed_m_s"] < 3179 + 1 and (tmp_path / "m.png").stat().st_size > 0
    assert modes.main(["vertical_3km", "--top", "free", "--count", "2"]) == 0
    free = json.loads(capsys.readouterr().out)
    assert free["frequencies_hz"][0] > out["frequencies_hz"][0]
    assert modes.main(["no_such_string"]) == 2
    assert "unknown string" in capsys.readouterr().err
