"""The sweep's time left counts from the first result, not from when the bar appeared."""

from __future__ import annotations

import io

from controller.sweep.progress import SweepProgress


class Clock:
    def __init__(self):
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def test_time_left_starts_from_the_rate_of_the_first_points_not_the_start_up():
    clock, out = Clock(), io.StringIO()
    bar = SweepProgress(total=110, initial=10, file=out, clock=clock, mininterval=0)
    assert bar.real_rate is None and "?" in str(bar)
    clock.now = 30.0  # the cluster started and the workers imported everything: the first result
    bar.update(2)
    assert bar.real_rate is None  # one result tells no rate
    for _ in range(4):  # then a point every 0.5 s
        clock.now += 0.5
        bar.update(1)
    # 4 points in 2 s since the first result; 94 left at 2 per second: 47 s
    assert bar.real_rate == 4 / 2.0
    assert bar.format_dict["rate"] == 2.0
    assert "00:47" in str(bar)
    bar.close()
