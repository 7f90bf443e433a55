"""The ``grdf`` subcommands, one module each, registered in :data:`grdf.cli.COMMANDS`."""
