"""Subcommands of the `jaxship` command line, one module each."""
