"""Command-line interface: sub-commands are found through entry points."""
