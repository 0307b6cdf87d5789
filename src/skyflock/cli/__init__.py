"""The ``skyflock`` command line: ``main`` holds the typer app and its commands, ``sweep`` the
actions of ``skyflock sweep``. A thin layer over library functions; heavy modules are imported
inside the commands, so ``skyflock --help`` is instant."""

from skyflock.cli.main import app, main

__all__ = ["app", "main"]
