"""Command-line entry points. Each ``main(argv=None) -> int`` returns the exit code:
0 ok, 1 failure, 2 usage error."""
