"""The player's schedule: recorded reception times scaled by the rate factor, or none at all."""
import pytest

from gravbal_analysis.nodes.player_node import playback_schedule

T0 = 1_800_000_000 * 10 ** 9


def test_original_timing_rate_factor_and_as_fast_as_possible():
    times = [T0, T0 + 10 ** 6, T0 + 3 * 10 ** 6, T0 + 10 ** 9]
    assert playback_schedule(times, 1.0) == pytest.approx([0.0, 1e-3, 3e-3, 1.0])
    assert playback_schedule(times, 2.0) == pytest.approx([0.0, 0.5e-3, 1.5e-3, 0.5])
    assert playback_schedule(times, 0.0) == [0.0] * 4
    assert playback_schedule([], 1.0) == []
    with pytest.raises(ValueError, match='rate'):
        playback_schedule(times, -1.0)
