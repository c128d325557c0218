"""The `rmrc` and `rmr` commands.

Owns argument parsing, output formatting and exit codes (0 ok, 1 errors in
the user's input, 2 usage errors, 3 internal errors). Each subcommand lives
in its own module and is loaded lazily from the tables in `rmrc.py` and
`rmr.py`. May import every other package; nothing imports it.
"""
