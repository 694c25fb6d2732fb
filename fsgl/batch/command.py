"""`fsgl batch` on the command line: its options and the command."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from fsgl.arguments import EXAMPLES, non_negative_int, positive_int
from fsgl.batch.progress import BatchReport
from fsgl.batch.run import DEFAULT_RETRY, run_batch
from fsgl.errors import FsglError


def add_batch_parser(subparsers: Any) -> None:
    """Add ``batch`` and its options to an argparse subparsers object."""
    parser = subparsers.add_parser(
        "batch", help="many renders from one spec: scenes x maps x samplers, resumable, local or on Ray",
        examples=EXAMPLES["batch"],
        description="Render the jobs of a batch spec (TOML: a [batch] table whose lists multiply into "
                    "jobs, and/or [[job]] tables) into DIR/<job id>.exr, with DIR/manifest.jsonl "
                    "recording each finished or failed job; or a data set ([dataset]: camera sets, "
                    "transforms.json, cameras.json, COCO masks, BOP poses). Run it again to finish an "
                    "interrupted batch.")
    parser.add_argument("spec", type=Path, help="the batch spec (.toml); give it before --ray")
    parser.add_argument("--out-dir", type=Path, required=True, metavar="DIR",
                        help="output folder, created if missing")
    parser.add_argument("--workers", type=positive_int, default=None,
                        help="worker processes (default: the cores; with --ray: the cluster's GPUs, else its CPUs)")
    parser.add_argument("--ray", nargs="?", const=True, default=None, metavar="ADDRESS",
                        help="run the workers as Ray actors: on the cluster at ADDRESS, or without it on a "
                             "Ray instance started here on 127.0.0.1 (needs fsgl[ray])")
    parser.add_argument("--retry", type=non_negative_int, default=DEFAULT_RETRY,
                        help=f"tries more for a job whose worker died or that failed unexpectedly "
                             f"(default {DEFAULT_RETRY}); bad input is not retried")
    parser.add_argument("--png", action="store_true",
                        help="also write DIR/<job id>.png (at the spec's exposure)")
    parser.add_argument("--quiet", action="store_true", help="no progress line (failures and the summary remain)")


def cmd_batch(args: argparse.Namespace) -> int:
    report = BatchReport(sys.stderr, live=not args.quiet)
    summary = run_batch(args.spec, args.out_dir, workers=args.workers, ray=args.ray, retry=args.retry,
                        png=args.png, report=report)
    print(summary.describe())
    if summary.failed:
        raise FsglError(f"{len(summary.failed)} of {summary.total} jobs failed; their errors are in "
                        f"{summary.manifest}; run the batch again to retry them")
    return 0
