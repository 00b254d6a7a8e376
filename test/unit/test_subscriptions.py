"""ConnectionWatch: when a subscription that lost a publisher's connection is made again."""

import math

import pytest

from airground_formation.station.subscriptions import ConnectionWatch


def test_a_connected_subscription_is_never_made_again():
    watch = ConnectionWatch(grace=2.0)
    assert not any(watch.check(t, 1, 1) for t in range(100))
    assert not any(watch.check(t, 0, 0) for t in range(100, 200))  # no publisher listed
    assert watch.resubscribed == 0


def test_a_lost_connection_is_made_again_after_the_grace_and_only_then():
    watch = ConnectionWatch(grace=2.0)
    assert not watch.check(10.0, 0, 1)   # first seen short
    assert not watch.check(11.9, 0, 1)
    assert watch.check(12.0, 0, 1)
    assert watch.resubscribed == 1
    # counting restarts: the new subscription gets its own grace to connect
    assert not watch.check(12.5, 0, 1)
    assert not watch.check(14.4, 0, 1)
    assert watch.check(14.5, 0, 1)
    assert watch.resubscribed == 2


def test_one_missing_publisher_of_two_counts():
    watch = ConnectionWatch(grace=1.0)
    assert not watch.check(0.0, 1, 2)
    assert watch.check(1.0, 1, 2)


def test_a_connection_made_within_the_grace_resets_the_count():
    watch = ConnectionWatch(grace=2.0)
    assert not watch.check(0.0, 0, 1)
    assert not watch.check(1.5, 1, 1)    # connected: a new publisher, not a lost one
    assert not watch.check(2.5, 0, 1)    # short again from 2.5 s
    assert not watch.check(4.0, 0, 1)
    assert watch.check(4.5, 0, 1)


@pytest.mark.parametrize("grace", [0.0, -1.0, math.nan, math.inf])
def test_a_bad_grace_is_refused_by_name(grace):
    with pytest.raises(ValueError, match="grace"):
        ConnectionWatch(grace=grace)
