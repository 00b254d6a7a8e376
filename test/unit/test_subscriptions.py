"""ConnectionWatch: when a subscription that lost a publisher's connection is made again."""

import math

import pytest

from airground_formation.station.subscriptions import ConnectionWatch


def test_a_connected_subscription_is_never_made_again():
    watch = ConnectionWatch(grace=2.0)
    assert not any(watch.check(t, 1, 1) for t in range(100))
    assert not any(watch.check(t, 0, 0) for t in range(100, 200))  # no publisher listed
    assert watch.attempts == 0


def test_a_lost_connection_is_made_again_after_the_grace_and_only_then():
    watch = ConnectionWatch(grace=2.0)
    assert not watch.check(10.0, 0, 1)   # first seen short
    assert not watch.check(11.9, 0, 1)
    assert watch.check(12.0, 0, 1)
    assert watch.attempts == 1
    # counting restarts: the new subscription gets its own grace to connect, twice as
    # long since the last attempt did not help (a publisher that died still listed)
    assert not watch.check(12.5, 0, 1)
    assert not watch.check(16.4, 0, 1)
    assert watch.check(16.5, 0, 1)
    assert watch.attempts == 2
    assert watch.grace == 8.0


def test_the_wait_doubles_up_to_the_limit_and_comes_back_once_connected():
    watch = ConnectionWatch(grace=1.0, max_grace=4.0)
    t, graces = 0.0, []
    for _ in range(5):
        assert not watch.check(t, 0, 1)
        grace = watch.grace
        graces.append(grace)
        t += grace
        assert watch.check(t, 0, 1)
    assert graces == [1.0, 2.0, 4.0, 4.0, 4.0]
    assert not watch.check(t + 1.0, 1, 1)
    assert watch.grace == 1.0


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


def test_a_max_grace_below_the_grace_is_refused():
    with pytest.raises(ValueError, match="max_grace"):
        ConnectionWatch(grace=2.0, max_grace=1.0)
