"""The ``naogait`` command line: one click group, one module per subcommand."""

from __future__ import annotations

import click

from naogait import __version__


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="naogait")
def main() -> None:
    """naogait: omnidirectional walking engine for the NAO humanoid."""


def _register() -> None:
    # Each subcommand lives in its own module; importing it is cheap (heavy imports are
    # inside the command functions).
    from naogait.cli.bench import bench
    from naogait.cli.demo import demo

    main.add_command(bench)
    main.add_command(demo)


_register()
