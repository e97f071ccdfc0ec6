"""One module per `taiso` subcommand."""
