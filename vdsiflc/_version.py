__version__ = "0.1.0"  # the one home of the version: pyproject.toml reads it, the FMUs and files carry it
