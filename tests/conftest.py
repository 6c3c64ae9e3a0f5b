"""Shared test configuration: a derandomized Hypothesis profile so CI runs are repeatable."""

from hypothesis import HealthCheck, settings

settings.register_profile(
    "walker", derandomize=True, deadline=None, max_examples=60,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile("walker")


# --- rendering tests: Mitsuba's scalar_rgb variant, selected in one place ------------------------------------
import gc  # noqa: E402

import pytest  # noqa: E402


@pytest.fixture
def mitsuba_variant():
    """``mitsuba`` with the scalar_rgb variant selected (``mitsuba_scenes.mitsuba.ensure_variant``);
    collects garbage afterwards so old scenes do not linger between render tests (live scenes slow Mitsuba's
    renders down and its reload grows memory, mitsuba3#1890)."""
    from mitsuba_scenes.mitsuba import ensure_variant

    yield ensure_variant()
    gc.collect()
