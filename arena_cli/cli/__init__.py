"""The `arena` command line: the app and its commands."""
