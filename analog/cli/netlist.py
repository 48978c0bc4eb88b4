"""``analog netlist``: the netlist ngspice would run for the single valve, or the library."""

from __future__ import annotations

from analog.cli.commands import command_help
from analog.cli.common import add_run_args, add_spice_args, add_valve_args, spice_settings, system_from


def cmd_netlist(args) -> int:
    """Print the single valve's netlist, ``netlists/valve.lib``, or regenerate ``netlists/``."""
    from analog.backends.spice.library import valve_library
    from analog.backends.spice.netlist import system_netlist

    if args.lib:
        print(valve_library(), end="")
        return 0
    if args.write_examples:
        from analog.scenes.examples import write_examples

        for path in write_examples():
            print(f"wrote {path}")
        return 0
    from analog.scenes.single_valve import start_state

    system = system_from(args)
    start = start_state(system, args.start, args.dp0, args.x0)
    print(system_netlist(system, start, args.duration, spice_settings(args), measures=True), end="")
    return 0


def register(sub) -> None:
    """Add ``analog netlist`` to the ``analog`` parser."""
    net = sub.add_parser(
        "netlist",
        help=command_help("netlist"),
        description="The single valve's netlist as `analog simulate` runs it: the same model, start and "
        "ngspice flags. A scene's netlist: `analog scenes NAME`; a netlist file runs as `analog simulate FILE.cir`.",
    )
    add_valve_args(net)
    add_run_args(net)
    add_spice_args(net)
    net.add_argument("--lib", action="store_true", help="print netlists/valve.lib instead")
    net.add_argument(
        "--write-examples",
        action="store_true",
        help="regenerate netlists/valve.lib and the example netlists in netlists/",
    )
    net.set_defaults(func=cmd_netlist)
