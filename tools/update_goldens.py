"""Re-render the regression suite's goldens (tests/golden/) and say what changed.

    python tools/update_goldens.py                 # every case
    python tools/update_goldens.py --cases clear_sky-fs   # cases whose name contains this
    python tools/update_goldens.py --check         # render and report, write nothing

Refuses to run when the environment variable CI is set (goldens must not be regenerated
silently by a CI job, which would make every regression pass) unless --force-in-ci is
given. For each case it prints whether the GOLDEN_SEED render is new, unchanged or
changed (with the tight comparison's numbers against the old golden), and for random
samplers how far the mean image moved, in units of its standard error.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))  # the harness lives in tests/

from fsgl.errors import FsglError  # noqa: E402
from fsgl.gl import create_headless_context  # noqa: E402
from regression import (GOLDEN_DIR, STAT_SEEDS, Case, Golden, RendererPool, builtin_fingerprint, cases,
                             compare_tight, iter_cases, read_golden, read_manifest, render_golden,
                             suite_settings, write_golden, write_manifest)


def describe_change(case: Case, new: Golden, old: Golden | None) -> tuple[bool, str]:
    """Whether ``new`` differs from ``old`` at all (None: there was no golden), and how."""
    kind = f"random, K={len(STAT_SEEDS)}" if new.random else "deterministic"
    if old is None:
        return True, f"new ({kind})"
    if old.image.shape != new.image.shape:
        return True, f"changed: size {old.image.shape} -> {new.image.shape}"
    same_image = np.array_equal(old.image, new.image)
    if same_image:
        parts = ["image unchanged"]
    else:
        verdict = compare_tight(case, new.image, old.image)
        parts = [f"image {'within tolerance' if verdict.passed else 'CHANGED'}: {verdict.summary}"]
    if old.random != new.random:
        return True, "; ".join(parts + [f"now {kind}"])
    if new.moments is None or old.moments is None:
        return not same_image, parts[0]
    # As stored: the goldens hold float32, a fresh render's moments may be float64.
    same_mean = np.array_equal(new.moments.mean.astype(np.float32), old.moments.mean.astype(np.float32))
    if same_mean:
        parts.append("mean unchanged")
    else:
        # In standard errors of the difference of two K-render means.
        error = np.sqrt(np.maximum(old.moments.var, 1e-30) * 2.0 / len(STAT_SEEDS))
        shift = np.abs(new.moments.mean - old.moments.mean) / error
        parts.append(f"mean moved by up to {shift.max():.1f} standard errors "
                     f"(mean ratio {new.moments.mean.sum() / old.moments.mean.sum():.6f})")
    return not (same_image and same_mean), "; ".join(parts)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cases", default=None, metavar="TEXT",
                        help="only cases whose name (visibility-map-sampler) contains TEXT")
    parser.add_argument("--golden-dir", type=Path, default=GOLDEN_DIR,
                        help=f"where the goldens live (default {GOLDEN_DIR})")
    parser.add_argument("--check", action="store_true", help="render and report changes, write nothing")
    parser.add_argument("--force-in-ci", action="store_true",
                        help="run even though the environment variable CI is set")
    args = parser.parse_args(argv)
    if os.environ.get("CI") and not args.force_in_ci and not args.check:
        print("update_goldens: refusing to rewrite goldens in CI (CI is set); "
              "pass --force-in-ci if that is really intended", file=sys.stderr)
        return 2
    selected = list(iter_cases(args.cases))
    if not selected:
        print(f"update_goldens: no case name contains {args.cases!r}", file=sys.stderr)
        return 2
    try:
        manifest = read_manifest(args.golden_dir)
    except FsglError:
        manifest = {}
    case_info = manifest.get("cases", {})
    if manifest and manifest.get("settings") != suite_settings() and len(selected) < len(cases()):
        print("update_goldens: the suite's settings changed since the goldens were made; "
              "update every case (no --cases)", file=sys.stderr)
        return 2
    ctx = create_headless_context()
    pool = RendererPool(ctx)
    fingerprint = builtin_fingerprint(ctx)
    changed = 0
    try:
        for case in selected:
            start = time.perf_counter()
            try:
                old: Golden | None = read_golden(case, args.golden_dir)
            except FsglError:
                old = None
            new = render_golden(pool.get(case), case)
            differs, line = describe_change(case, new, old)
            changed += differs
            print(f"{case.name}: {line} [{time.perf_counter() - start:.1f} s]", flush=True)
            if not args.check:
                write_golden(new, case, args.golden_dir)
                files = sorted(p.name for p in case.golden_paths(args.golden_dir).values() if p.is_file())
                case_info[case.name] = {"random": new.random, "spp": case.spp, "files": files,
                                        "driver": ctx.info["GL_RENDERER"], "builtins": fingerprint}
        if not args.check:
            write_manifest(args.golden_dir, case_info)
    finally:
        pool.release()
        ctx.release()
    verb = "would change" if args.check else "changed"
    print(f"{changed} of {len(selected)} cases {verb}" + ("" if args.check else f"; goldens in {args.golden_dir}"))
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except FsglError as exc:
        print(f"update_goldens: {exc}", file=sys.stderr)
        sys.exit(1)
