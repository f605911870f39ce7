"""Subcommands of the ``tmpjump`` CLI, one module each (see :mod:`tmpjump.cli`).

A module in this list provides ``register(subparsers)``, which adds its parser and sets
``handler`` (a function ``args -> int`` returning the exit status) with ``set_defaults``.
"""

COMMAND_MODULES: tuple[str, ...] = (
    "tmpjump.commands.all",
    "tmpjump.commands.curve",
    "tmpjump.commands.jump",
    "tmpjump.commands.report",
    "tmpjump.commands.build",
    "tmpjump.commands.linearize",
    "tmpjump.commands.ssp",
    "tmpjump.commands.crosscheck",
    "tmpjump.commands.validate",
    "tmpjump.commands.sweep",
    "tmpjump.commands.optimize",
    "tmpjump.commands.calibrate",
    "tmpjump.commands.cycle",
    "tmpjump.commands.crease_stiffness",
)
