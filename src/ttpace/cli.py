"""Command line: ``ttpace SUBCOMMAND ...``. Each subcommand is one pipeline step."""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

from .errors import InputError

log = logging.getLogger("ttpace")


def _course(args):
    from . import course as C
    from . import plots

    settings = C.CourseSettings(grid_step_m=args.grid_step_m, slope_k=args.slope_k,
                                radius_points=args.radius_points,
                                min_segment_length_m=args.min_segment_length_m)
    course, segments, meta = C.build_course(args.track, settings)
    out = Path(args.output)
    seg_path = Path(args.segments) if args.segments else out.with_name(out.name.replace(".parquet", "") + ".segments.csv")
    C.write_course(course, meta, out)
    from .errors import atomic_output
    with atomic_output(seg_path) as tmp:
        segments.to_csv(tmp, index=False, float_format="%.6g")
    if args.figures:
        name = C.course_name(args.track) if not args.name else args.name
        fig_dir = Path(args.figures)
        md = {"source": meta["source_file"], "sha256": meta["source_sha256"]}
        plots.save(plots.course_3d(course, name), fig_dir / f"course-{name}-3d", metadata=md)
        plots.save(plots.course_radius(course, name), fig_dir / f"course-{name}-radius", metadata=md)
        plots.save(plots.course_segments(course, segments, name), fig_dir / f"course-{name}-segments",
                   metadata=md)
    print(json.dumps({k: meta[k] for k in ("total_length_m", "elevation_gain_m", "n_segments")}))


def build_parser():
    p = argparse.ArgumentParser(prog="ttpace", description=__doc__)
    p.add_argument("-v", "--verbose", action="store_true")
    sub = p.add_subparsers(dest="command", required=True)

    c = sub.add_parser("course", help="grid and segment a course (GPX or NAME.profile.csv)")
    c.add_argument("track")
    c.add_argument("-o", "--output", required=True, help="course Parquet")
    c.add_argument("--segments", help="segments CSV (default: beside the Parquet)")
    c.add_argument("--figures", help="folder for the course figures")
    c.add_argument("--name", help="course name in figure titles and file names")
    c.add_argument("--grid-step-m", type=float, default=10.0)
    c.add_argument("--slope-k", type=int, default=5)
    c.add_argument("--radius-points", type=int, default=7)
    c.add_argument("--min-segment-length-m", type=float, default=800.0)
    c.set_defaults(func=_course)
    return p


def main(argv=None):
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="ttpace: %(levelname)s: %(message)s")
    try:
        args.func(args)
    except InputError as exc:
        print(f"ttpace: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
