"""A host's staggered starts (fracmon_ros/core/fleet/stagger.py)."""

from __future__ import annotations

import pytest

from fracmon_ros.core.fleet.stagger import MAX_SPREAD, start_phase


def test_phases_spread_one_hop_evenly():
    # four estimates per period: a hop is a quarter period, four formations a sixteenth apart
    assert [start_phase(j, 4, hops=4) for j in range(4)] == pytest.approx(
        [0.0, 1 / 16, 2 / 16, 3 / 16], abs=1e-15)
    # one per period: the hop is the whole period, at most MAX_SPREAD of it
    assert start_phase(49, 50, hops=1) == pytest.approx(49 / 50 * MAX_SPREAD, abs=1e-15)
    assert start_phase(1, 2, hops=1, most=0.5) == pytest.approx(0.25, abs=1e-15)
    assert start_phase(0, 1, hops=3) == 0.0


@pytest.mark.parametrize(("j", "n", "hops", "most", "match"), [
    (4, 4, 1, 1.0, "formation 4 of 4"), (-1, 4, 1, 1.0, "formation -1 of 4"),
    (0, 0, 1, 1.0, "formation 0 of 0"), (0, 4, 0, 1.0, "hops = 0"),
    (0, 4, 1, -0.1, "most = -0.1")])
def test_refusals_name_the_input(j, n, hops, most, match):
    with pytest.raises(ValueError, match=match):
        start_phase(j, n, hops, most)
