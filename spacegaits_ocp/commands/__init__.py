"""Sub-commands of ``spacegaits``.

Each module here defines ``register(subparsers)`` (adds its argparse parser,
with ``set_defaults(run=run)``) and ``run(args) -> int`` (the exit code).
``spacegaits_ocp.cli.COMMAND_MODULES`` lists them in the order of ``--help``.
"""
