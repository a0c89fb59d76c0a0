"""Subcommands of ``crh-opt`` (one module each: ``configure(parser)`` and ``run(args)``)."""
