"""Run an emulated XBee-PRO radio network: one serial port per radio, until interrupted.

Prints one line per radio (``radio <n> <64-bit address> <serial path> [tcp:<port>]``) on
standard output once every port is ready, then serves until SIGINT/SIGTERM; statistics go to
``--stats`` (default DIR/link-stats.json) on exit and on SIGUSR1. ``--config FILE`` is either a
radio network configuration written by `swarm run` (RUN/config/link.json) or `swarm configs`,
which holds everything (then no other option is given), or a YAML file with the keys of a
scenario's ``link:`` section, which the options below override.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, TypedDict

from link.config import MAX_NODES
from swarm.errors import UsageError

if TYPE_CHECKING:
    from link.config import LinkConfig, NetworkConfig


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--nodes", type=int, metavar="N",
                        help=f"number of radios (1..{MAX_NODES}; required without a "
                        "configuration file)")
    parser.add_argument("--dir", metavar="DIR",
                        help="directory for the radio-<n> symlinks (required without a "
                        "configuration file)")
    parser.add_argument("--firmware", choices=("802.15.4", "digimesh"),
                        help="firmware personality (default 802.15.4)")
    parser.add_argument("--api-mode", type=int, choices=(1, 2), help="AP setting (default 1)")
    parser.add_argument("--config", metavar="FILE", help="a radio network configuration "
                        "(config/link.json), or a YAML file with the link: section's keys")
    parser.add_argument("--feed-port", type=int, metavar="P",
                        help="UDP port for the sim feed (0 = any free port)")
    parser.add_argument("--tcp-base", type=int, metavar="PORT",
                        help="radio n also listens on TCP PORT+n-1 (pyserial socket://)")
    parser.add_argument("--stats", metavar="FILE", help="statistics JSON path")
    parser.add_argument("--seed", type=int, help="random seed of the channel model")


_OPTIONS = ("nodes", "dir", "firmware", "api_mode", "feed_port", "tcp_base", "stats", "seed")


def run(args: argparse.Namespace) -> int:
    # imported here so that listing the commands stays cheap
    from link.emulator import Emulator

    network = _resolved(args.config) if args.config else None
    if network is not None:
        given = [f"--{name.replace('_', '-')}" for name in _OPTIONS
                 if getattr(args, name) is not None]
        if given:
            raise UsageError(f"--config {args.config}: {', '.join(given)} cannot be given too "
                             "(the file holds every setting)")
        config, nodes = network.link, network.nodes
        directory, stats = network.radio_dir, network.stats_path
        lockstep = network.lockstep
    else:
        config, nodes, directory, stats = _from_options(args)
        lockstep = False
    emu = Emulator(config, nodes, directory, stats_path=stats, lockstep=lockstep)
    try:
        try:
            radios = emu.start()
        except OSError as exc:
            raise UsageError(f"cannot set up the radios: {exc}") from None
        for info in radios:
            print(info.line())
        if emu.feed_address is not None:
            host, port = emu.feed_address
            print(f"feed udp {host}:{port}", file=sys.stderr)
        sys.stdout.flush()
        from swarm.profiling import maybe_profile

        with maybe_profile("link"):
            emu.run()
    finally:
        emu.close()
    return 0


def _resolved(path: str) -> NetworkConfig | None:
    """The file's NetworkConfig when it is a resolved configuration file, else None."""
    from link.config import NetworkConfig
    from wire import configfile

    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return None  # not JSON (or not readable): the YAML reader says what is wrong
    if not configfile.is_config_document(doc):
        return None
    try:
        return NetworkConfig.load(path)
    except configfile.ConfigFileError as exc:
        raise UsageError(str(exc)) from None


class _Overrides(TypedDict, total=False):
    """The LinkConfig fields the options set, typed so that `dataclasses.replace` is checked."""

    firmware: str
    api_mode: int
    feed_port: int
    tcp_base_port: int
    seed: int


def _from_options(args: argparse.Namespace) -> tuple[LinkConfig, int, str, str | None]:
    from link.config import LinkConfig  # noqa: F811 (the class, not only its annotation)
    from swarm.scenario.link_section import load_link_config

    if args.nodes is None or args.dir is None:
        raise UsageError("--nodes and --dir are required (or --config with a radio network "
                         "configuration file)")
    if not 1 <= args.nodes <= MAX_NODES:
        raise UsageError(f"--nodes {args.nodes}: expected 1..{MAX_NODES}")
    config = load_link_config(args.config, nodes=args.nodes) if args.config else LinkConfig()
    overrides: _Overrides = {}
    if args.firmware is not None:
        overrides["firmware"] = args.firmware
    if args.api_mode is not None:
        overrides["api_mode"] = args.api_mode
    if args.feed_port is not None:
        overrides["feed_port"] = args.feed_port
    if args.tcp_base is not None:
        overrides["tcp_base_port"] = args.tcp_base
    if args.seed is not None:
        overrides["seed"] = args.seed
    try:
        config = dataclasses.replace(config, **overrides)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    for node, _ in config.positions_m:
        if node > args.nodes:
            raise UsageError(f"static position for node {node} but --nodes is {args.nodes}")
    if config.tcp_base_port is not None and config.tcp_base_port + args.nodes - 1 > 65535:
        raise UsageError(f"--tcp-base {config.tcp_base_port}: ports beyond 65535 for "
                         f"{args.nodes} radios")
    return config, args.nodes, args.dir, args.stats
