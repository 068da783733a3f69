"""The scenario language: frozen pydantic models, YAML loading with a source map, checks.

This package imports nothing else of rodplan's.
"""
