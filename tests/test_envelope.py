"""Fixation envelope: slip of the fixed supports grows with speed and with low f_max."""

from __future__ import annotations

import pytest

from crawler_env.sweeps import envelope


@pytest.mark.slow
def test_slip_grows_as_the_maneuver_speeds_up_and_f_max_drops(tmp_path):
    points = envelope.sweep([2.0, 8.0], [0.3, 0.6], [0.1], workers=1, progress=False)
    slip = {(p.maneuver_time_s, p.f_max): p.max_slip_fixed_rel for p in points}
    assert slip[(2.0, 0.6)] > 2 * slip[(8.0, 0.6)]  # faster: the supports slip more
    assert slip[(8.0, 0.3)] > slip[(8.0, 0.6)]  # less static friction: more slip
    assert slip[(8.0, 0.6)] < envelope.SLIP_LIMIT_REL  # the defaults hold (assumption 3)
    csv = envelope.write_csv(points, tmp_path / "e.csv").read_text().splitlines()
    assert csv[0] == "maneuver_time_s,f_max,f_min,max_slip_fixed_rel,success" and len(csv) == 5
    assert envelope.plot(points, tmp_path / "e.png").stat().st_size > 10_000


def test_f_min_above_f_max_is_skipped_and_bad_values_raise():
    assert envelope.sweep([4.0], [0.2], [0.3], progress=False) == []
    with pytest.raises(ValueError, match="times_s"):
        envelope.sweep([0.0], [0.5], [0.1], progress=False)
    with pytest.raises(ValueError, match="f_maxs must not be empty"):
        envelope.sweep([1.0], [], [0.1], progress=False)
