"""The command line: each subcommand calls one library function."""
