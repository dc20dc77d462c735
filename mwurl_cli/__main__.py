"""`python -m mwurl_cli` runs the mwurl command line."""

from mwurl_cli.cli import app

app()
