#!/usr/bin/env python3
"""svocast beside Embree in one command: the same rays, rounds alternating, the
medians and the ratios (issue 14's comparison). Python 3.8+, standard library
only.

    tools/versus_embree.py --embree ../anchors/embree_cast --mesh dragon.obj \\
        --svo d10.svo [--rounds 3] [--packets 8,16] [--threads 2] [--frames 10] \\
        [--width 1024 --height 768] [--eye X,Y,Z --target X,Y,Z --fov 40] \\
        [--svocast target/release/svocast] [--args "--leaf plane"]

`--embree` is the harness `../shared/anchors/build.sh` builds (`embree_cast`);
`--mesh` the triangle mesh it casts at (an OBJ: `ply2obj.py` converts the
dragon), `--svo` the octree of the same mesh. Without `--eye`, both are given
the camera of the harness's own framing of the mesh (eye = centre + (0.25, 0.2,
1.0)·extent, fov 40°) as its record reports it after one small frame, so the
rays are the same. Each round
runs Embree once per `--packets` size (its coherent ray packets: 8 is a 4×2
block, 16 a 4×4 one; which is faster depends on the CPU) and then `svocast
render --json` with `--args`. A machine shared with other work moves every
figure: the ratios within a round are the ones to quote, and the summary gives
their median.
"""

import argparse
import os
import shutil
import statistics
import sys
import tempfile

from runs import add_frame_options, json_line, parse, run


def framing(a):
    """The harness's framing of the mesh, from the camera its record reports,
    given to both so that they cast the same rays."""
    rec = json_line(run([a.embree, a.mesh, "--json", "--width", "64", "--height", "48", "--frames", "1"]), a.embree)
    point = lambda v: ",".join(repr(float(x)) for x in v)  # noqa: E731
    return ["--eye", point(rec["eye"]), "--target", point(rec["target"]), "--fov", "40"]


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--embree", default=os.environ.get("EMBREE_CAST", "embree_cast"), help="the Embree harness")
    p.add_argument("--mesh", required=True, help="the mesh Embree casts at (OBJ)")
    p.add_argument("--svo", required=True, help="the octree svocast renders (or a mesh, with --args '--levels N')")
    p.add_argument("--packets", default="8,16", help="Embree packet sizes, comma-separated (1, 4, 8, 16)")
    p.add_argument("--args", default="", help="more arguments for svocast render, e.g. '--leaf plane'")
    add_frame_options(p)
    a = parse(p, ("--eye", "--target", "--args"))
    for path, what in ((a.mesh, "--mesh"), (a.svo, "--svo")):
        if not os.path.isfile(path):
            sys.exit(f"{path} ({what}): no such file")
    try:
        packets = [int(k) for k in a.packets.split(",")]
    except ValueError:
        sys.exit(f"--packets {a.packets}: not a list of numbers")
    camera = ["--eye", a.eye, "--target", a.target, "--fov", a.fov] if a.eye else framing(a)
    common = ["--width", str(a.width), "--height", str(a.height), "--frames", str(a.frames)]
    common += ["--threads", str(a.threads)] + camera
    names = [f"embree{k}" for k in packets] + ["svocast"]
    figures = {n: [] for n in names}
    ratios = {n: [] for n in names[:-1]}
    print(f"camera: {' '.join(camera)}")
    scratch = tempfile.mkdtemp(prefix="versus_embree.")
    picture = os.path.join(scratch, "render.png")
    try:
        for r in range(a.rounds):
            row = {}
            for k in packets:
                out = run([a.embree, a.mesh, "--json", "--packet", str(k)] + common)
                row[f"embree{k}"] = json_line(out, a.embree)["mrays_per_s"]
            cmd = [a.svocast, "render", a.svo, "--json", "-o", picture] + common + a.args.split()
            rec = json_line(run(cmd), a.svocast)
            row["svocast"] = rec["mrays_per_s"]
            for n in names:
                figures[n].append(row[n])
            for n in ratios:
                ratios[n].append(row["svocast"] / row[n])
            label = f"svocast {rec['algo']} ({rec['leaf']} leaves)"
            cells = ", ".join(f"{n} {row[n]:.2f}" for n in names[:-1])
            rs = ", ".join(f"{row['svocast'] / row[n]:.2f}x {n}" for n in ratios)
            print(f"round {r + 1}: {cells}, {label} {row['svocast']:.2f} Mrays/s ({rs})")
    finally:
        shutil.rmtree(scratch)
    print("median Mrays/s: " + ", ".join(f"{n} {statistics.median(figures[n]):.2f}" for n in names))
    print("median ratio, svocast to " + ", ".join(f"{n} {statistics.median(ratios[n]):.2f}x" for n in ratios))


if __name__ == "__main__":
    main()
