"""The commands of the ``rodplan`` CLI, one module each, registered in :mod:`rodplan.cli`."""
