"""The hypothesis profile shared by the property-based fuzz tests (``test_fuzz_*.py``)."""

from hypothesis import HealthCheck, settings

CASES = 150
FUZZ = settings(
    max_examples=CASES,
    deadline=None,
    derandomize=True,  # CI is reproducible; fuzz/fuzz_bridge.py explores further
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)
