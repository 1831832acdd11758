"""Shared fixtures: small images keep the suite fast on two cores."""

import pytest

SMALL = {"image_size": 32}


@pytest.fixture
def small():
    return dict(SMALL)
