"""``python -m rodplan`` runs the command-line interface."""

from rodplan.cli import main

main()
