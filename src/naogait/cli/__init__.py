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
    from naogait.cli.identify import identify
    from naogait.cli.plan import plan
    from naogait.cli.pose import pose
    from naogait.cli.reproduce import reproduce
    from naogait.cli.robot import robot
    from naogait.cli.sim_lola import sim_lola
    from naogait.cli.soak import soak
    from naogait.cli.walk import walk

    main.add_command(bench)
    main.add_command(demo)
    main.add_command(identify)
    main.add_command(plan)
    main.add_command(pose)
    main.add_command(reproduce)
    main.add_command(robot)
    main.add_command(sim_lola)
    main.add_command(soak)
    main.add_command(walk)


_register()
