"""The single source of rodplan's version number."""

__version__ = "0.1.0"
