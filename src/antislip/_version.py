"""The package version, in one place: read by the facade, the command line and, at build
time, by ``pyproject.toml`` (``[tool.setuptools.dynamic]``, without importing the package)."""

__version__ = "0.1.0"
