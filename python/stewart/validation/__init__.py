"""Independent checks of the core's model (MuJoCo, from PyPI, as the independent engine)."""
