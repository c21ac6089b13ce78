#!/usr/bin/env python3
"""A scripted fly-through for `svocast view`, and the frame rate it reaches
(issue 14: the viewer's frame rate at 1024x768). Python 3.8+, standard library
only.

    tools/flythrough.py script MODEL.svo -o fly.txt [--frames 300]
    svocast view MODEL.svo --script fly.txt --frame-log fly.csv
    tools/flythrough.py summary fly.csv [--skip 10]

`script` reads the model's root cube from `svocast info --json` and writes one
`camera` line and one frame per step of a smooth path: a full turn around the
cube's centre, seen from a little above, whose distance swings from a view of
the whole model (1.6 cube edges) in to a close-up (0.55) and back out twice, so
the run holds far views, where the level of detail stops rays early, and near
ones, where the surface fills the window at the deepest levels. Every camera
changes every frame, as a user flying would, so no frame is a repeat.

`summary` reads the `--frame-log` CSV and prints, leaving out the first
--skip frames (the window's mapping and the first pages' loading), the median
and p90 of the frame time and of each phase the viewer logs (trace, shade,
present...), and the frame rate of the median frame: the figure to quote.
"""

import argparse
import csv
import math
import signal
import statistics
import sys

from soak import PHASES, num, percentile, point, root_cube


def cmd_script(a):
    lo, size = root_cube(a.svocast, a.model)
    centre = [c + size / 2 for c in lo]
    lines = [
        f"# svocast fly-through: {a.model}, {a.frames} frames, one camera a frame",
        "# written by tools/flythrough.py",
    ]
    for i in range(a.frames):
        u = i / a.frames
        angle = 2 * math.pi * u
        # Far, near, far, near, far: two swings in one turn.
        d = size * (1.075 + 0.525 * math.cos(4 * math.pi * u))
        eye = [
            centre[0] + d * math.sin(angle),
            centre[1] + 0.35 * d,
            centre[2] + d * math.cos(angle),
        ]
        lines += [f"camera {point(eye)} {point(centre)}", "frames 1"]
    lines.append("quit")
    with open(a.output, "w") as f:
        f.write("\n".join(lines) + "\n")
    print(f"wrote {a.output}: {a.frames} frames")
    print(f"run: svocast view {a.model} --script {a.output} --frame-log fly.csv")


def cmd_summary(a):
    with open(a.log, newline="") as f:
        rows = list(csv.DictReader(f))
    body = rows[a.skip :]
    if len(body) < 2:
        sys.exit(f"{a.log}: {len(rows)} frames, {len(body)} after --skip {a.skip}: nothing to sum up")
    frame = [num(r, "frame_ms") for r in body]
    med = statistics.median(frame)
    print(
        f"{a.log}: {len(body)} frames (first {a.skip} left out): frame median {med:.2f} ms, "
        f"p90 {percentile(frame, 0.9):.2f} ms: {1000 / med:.1f} fps"
    )
    for phase in PHASES:
        v = [x for x in (num(r, phase) for r in body) if x is not None]
        if v:
            print(f"  {phase:12} median {statistics.median(v):7.2f}  p90 {percentile(v, 0.9):7.2f}")


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("script", help="write a fly-through script")
    s.add_argument("model", help="the .svo to fly around (its root cube places the path)")
    s.add_argument("-o", "--output", required=True)
    s.add_argument("--frames", type=int, default=300)
    s.add_argument("--svocast", default="target/release/svocast")
    m = sub.add_parser("summary", help="sum up a --frame-log CSV")
    m.add_argument("log")
    m.add_argument("--skip", type=int, default=10, help="frames left out at the start")
    a = p.parse_args()
    sys.exit(cmd_script(a) if a.cmd == "script" else cmd_summary(a))


if __name__ == "__main__":
    # Output piped into `head` and the like ends quietly, as a command-line
    # tool's should, rather than with a BrokenPipeError traceback.
    signal.signal(signal.SIGPIPE, signal.SIG_DFL)
    main()
