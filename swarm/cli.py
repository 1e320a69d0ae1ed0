"""The `swarm` command: one sub-command per module of :mod:`swarm.commands`.

Each command module defines ``HELP`` (one line), ``add_arguments(parser)`` and
``run(args) -> int``. Modules are imported only when listed or run, so that a light command
(``swarm obc``) does not pay for the heavy ones (plots, physics kernels).
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import pkgutil
import signal
import sys

from swarm import commands
from swarm.errors import UserError
from swarm.scenario.schema import ConfigError


def _command_names() -> list[str]:
    modules = pkgutil.iter_modules(commands.__path__)
    return sorted(m.name for m in modules if not m.name.startswith("_"))


def _help_line(name: str) -> str:
    # The help line is the module docstring's first line: reading it needs no import.
    spec = importlib.util.find_spec(f"swarm.commands.{name}")
    if spec is None or spec.origin is None:
        return ""
    with open(spec.origin, encoding="utf-8") as f:
        text = f.read(2000)
    quote = '"""'
    start = text.find(quote)
    if start < 0:
        return ""
    return text[start + 3 :].split("\n", 1)[0].strip().rstrip(".")


class _Version(argparse.Action):
    """``--version``: computed only when asked (it runs git once), not at every start."""

    def __init__(self, option_strings: list[str], dest: str, **kwargs: object) -> None:
        super().__init__(option_strings, dest, nargs=0, help="print the version and exit")

    def __call__(self, parser: argparse.ArgumentParser, *args: object) -> None:
        from obc.provenance import current

        p = current()
        commit = ("not a git checkout" if p.git_commit is None else f"git {p.git_commit}"
                  + (", uncommitted changes" if p.git_dirty else ""))
        print(f"swarm-hils {p.version} ({commit}; Python {p.python}, numpy {p.numpy}, "
              f"pymavlink {p.pymavlink}, Dask {p.dask}; host {p.host})")
        parser.exit()


def build_parser(selected: str | None) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="swarm",
        description="Software-in-the-loop MAVLink swarm stack (bearing-only formation control).",
    )
    parser.add_argument("--version", action=_Version)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in _command_names():
        if selected is not None and name == selected:
            module = importlib.import_module(f"swarm.commands.{name}")
            p = sub.add_parser(name, help=_help_line(name), description=module.__doc__)
            module.add_arguments(p)
            p.set_defaults(_module=module)
        else:
            sub.add_parser(name, help=_help_line(name), add_help=False)
    return parser


def main(argv: list[str] | None = None) -> int:
    # A shell without job control starts background jobs with SIGINT ignored, and Python then
    # never raises KeyboardInterrupt: Ctrl-C (SIGINT) must stop every command, exit 130, however
    # it was started (by a script, a test, a supervisor).
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    argv = list(sys.argv[1:] if argv is None else argv)
    selected = next((a for a in argv if not a.startswith("-")), None)
    if selected not in _command_names():
        selected = None
    parser = build_parser(selected)
    args = parser.parse_args(argv)
    module = getattr(args, "_module", None)
    if module is None:
        parser.print_help()
        return 2
    try:
        return int(module.run(args) or 0)
    except ConfigError as exc:
        print(f"swarm {args.command}: {exc}", file=sys.stderr)
        return 2
    except UserError as exc:
        print(f"swarm {args.command}: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print(f"swarm {args.command}: interrupted", file=sys.stderr)
        return 130
    except OSError as exc:  # a file a command could not write (a full disk) or read
        what = f"{exc.filename}: {exc.strerror}" if exc.filename and exc.strerror else str(exc)
        print(f"swarm {args.command}: {what}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
