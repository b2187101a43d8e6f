"""The handlers of the `disturb` subcommands, one module each, imported only when that command runs.

Each module's `command(args)` takes the parsed flags (see `disturb.cli.build_parser`), calls
the Python API and prints; it returns the exit status.
"""
