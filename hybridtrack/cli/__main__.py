"""``python -m hybridtrack.cli``: the ``hybridtrack`` command (where its script is not on PATH)."""

from hybridtrack.cli.main import main

main()
