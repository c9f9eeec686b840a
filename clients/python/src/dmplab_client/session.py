"""Opening a Zenoh session with zenoh's common flags (``-m/--mode``, ``-e/--connect``,
``-l/--listen``, ``-c/--config``, ``--no-multicast-scouting``), as zenoh's own examples and the
``dmplab`` CLI take them."""

from __future__ import annotations

import argparse
import json
from typing import Optional, Sequence

import zenoh

#: Where ``dmplab up`` listens by default.
DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"


def config(
    connect: Sequence[str] = (DEFAULT_ENDPOINT,),
    listen: Sequence[str] = (),
    mode: Optional[str] = None,
    config_file: Optional[str] = None,
    multicast_scouting: Optional[bool] = None,
) -> "zenoh.Config":
    """A Zenoh configuration: a file (JSON5) if given, overridden by the other arguments."""
    conf = zenoh.Config.from_file(config_file) if config_file else zenoh.Config()
    if mode:
        conf.insert_json5("mode", json.dumps(mode))
    if connect:
        conf.insert_json5("connect/endpoints", json.dumps(list(connect)))
    if listen:
        conf.insert_json5("listen/endpoints", json.dumps(list(listen)))
    if multicast_scouting is not None:
        conf.insert_json5("scouting/multicast/enabled", json.dumps(bool(multicast_scouting)))
    return conf


def add_session_args(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Adds zenoh's common flags to an argument parser."""
    parser.add_argument(
        "-m", "--mode", choices=["peer", "client", "router"], help="Zenoh session mode (default: peer)"
    )
    parser.add_argument(
        "-e",
        "--connect",
        action="append",
        metavar="ENDPOINT",
        help=f"endpoint to connect to, repeatable (default: {DEFAULT_ENDPOINT}, where `dmplab up` listens)",
    )
    parser.add_argument(
        "-l", "--listen", action="append", metavar="ENDPOINT", help="endpoint to listen on, repeatable"
    )
    parser.add_argument("-c", "--config", metavar="FILE", help="a Zenoh configuration file (JSON5)")
    parser.add_argument(
        "--no-multicast-scouting",
        action="store_true",
        help="disable multicast scouting (peers then meet only through --connect)",
    )
    return parser


def config_from_args(args: argparse.Namespace) -> "zenoh.Config":
    """The configuration the flags of :func:`add_session_args` describe."""
    connect = args.connect if args.connect else ([] if args.config else [DEFAULT_ENDPOINT])
    return config(
        connect=connect,
        listen=args.listen or (),
        mode=args.mode,
        config_file=args.config,
        multicast_scouting=False if args.no_multicast_scouting else None,
    )
