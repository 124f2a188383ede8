"""The command-line entry points and their one-line errors."""
