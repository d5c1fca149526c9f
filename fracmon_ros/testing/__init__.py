"""Harnesses for tests and benchmarks (not used by nodes or commands): a damage scenario run
offline block by block (``scenario.py``), simulated hosts as network namespaces (``netns.py``)."""
