"""Shared code of the Python scripts: FMU loading, the closed loop, norms, figures."""
