"""``python -m skyflock.cli``: the same as the ``skyflock`` command."""

from skyflock.cli.main import main

main()
