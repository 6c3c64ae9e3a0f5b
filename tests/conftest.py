"""Shared test configuration: a derandomized Hypothesis profile so CI runs are repeatable."""

from hypothesis import HealthCheck, settings

settings.register_profile(
    "walker", derandomize=True, deadline=None, max_examples=60,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile("walker")
