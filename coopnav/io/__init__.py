"""Log and result I/O at the edge: every input through one door, every output written whole.

Inputs: :mod:`coopnav.io.inputs` checks every path a user gives before anything
opens it, and :mod:`coopnav.io.parsing` parses every TOML and JSON text with
depth and size limits. Outputs: :mod:`coopnav.io.atomic`.
"""
