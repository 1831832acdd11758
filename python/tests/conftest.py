"""Shared fixtures: small images keep the suite fast on two cores."""

import os

import pytest

SMALL = {"image_size": 32}


@pytest.fixture
def small():
    return dict(SMALL)


# Ray (the cluster tests) keeps a one-machine cluster on the loopback address only when told
# so before it is imported; otherwise it binds to the address of the default route's interface.
os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
