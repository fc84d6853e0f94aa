"""``graphwrit3r train --config FILE [--set key=value ...]``."""

from __future__ import annotations

import argparse
import json

from graphwrit3r.cli_output import EXIT_USAGE, report
from graphwrit3r.model.training.config import TrainConfig


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", help="training config JSON (see model/training/configs/)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override one config field; VALUE is parsed as JSON when it can be")
    parser.add_argument("--out", help="output directory (overrides out_dir)")
    parser.add_argument("--default-malloc", action="store_true",
                        help="keep the C library's malloc defaults (see model/training/allocator.py)")


def _parse_value(text: str):
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def run(args: argparse.Namespace) -> int:
    data = TrainConfig.from_file(args.config).to_dict() if args.config else TrainConfig().to_dict()
    for item in args.set:
        key, sep, value = item.partition("=")
        if not sep:
            return report("train", "invalid_argument", f"--set expects KEY=VALUE, got {item!r}", EXIT_USAGE)
        data[key] = _parse_value(value)
    if args.out:
        data["out_dir"] = args.out
    from graphwrit3r.model.training.allocator import keep_freed_memory
    from graphwrit3r.model.training.trainer import Trainer

    if not args.default_malloc:
        keep_freed_memory()

    summary = Trainer(TrainConfig.from_dict(data)).train()
    print(json.dumps(summary))
    return 0
