#!/usr/bin/env python3
"""What level of detail costs: a deep octree with `--lod` against a shallow
one, the same camera and pixels, from eyes at several distances (issue 14's
level-of-detail bullet). Python 3.8+, standard library only.

    tools/lod_cost.py SHALLOW.svo DEEP.svo [--distances 1,1.5,2,2.5,3]
        [--eye X,Y,Z --target X,Y,Z --fov 40] [--algos packet-fast,scalar,esvo]
        [--lod 1] [--rounds 3] [--threads 2] [--frames 10]
        [--width 1024 --height 768] [--svocast target/release/svocast]

Both files must be voxelizations of one mesh (same root cube), at two depths,
e.g. `svocast voxelize dragon.ply.gz d8.svo --levels 8` and `... --levels 12`.
Distance f puts the eye at target + f·(eye − target): 1 is the camera given,
or without `--eye` svocast's own framing of the shallow tree. For each
distance and traversal, each round renders both trees with `--lod` (which
first alternates round by round) and takes each one's median frame time; the
ratio deep/shallow within a round is the figure to quote, and the summary
gives the median of the rounds' ratios and their range.

Per distance the table also says how large a shallow leaf is on screen (its
edge over the pixel footprint at the target's distance) and how the two
pictures differ (from `--depth-out`, one frame each): the share of hit pixels
that only one of them hits, and the median depth difference in shallow leaf
edges. Where a shallow leaf is wider than a pixel, the deep tree's picture has
detail the shallow one lacks, and `--lod` pays for it; the ratio then
measures how much finer than the shallow tree the pixels are.
"""

import argparse
import math
import os
import statistics
import struct
import sys
import tempfile

from runs import add_frame_options, json_line, parse, run


def vector(text, what):
    try:
        v = [float(x) for x in text.split(",")]
    except ValueError:
        v = []
    if len(v) != 3 or not all(math.isfinite(x) for x in v):
        sys.exit(f"{what} {text}: expected three finite numbers X,Y,Z")
    return v


def read_pfm(path):
    """The floats of a one-channel PFM (`svocast render --depth-out`)."""
    with open(path, "rb") as f:
        data = f.read()
    head, size, scale, body = data.split(b"\n", 3)
    if head != b"Pf":
        sys.exit(f"{path}: not a one-channel PFM")
    w, h = map(int, size.split())
    order = "<" if float(scale) < 0 else ">"
    n = w * h
    if len(body) < 4 * n:
        sys.exit(f"{path}: {len(body)} bytes of pixels, expected {4 * n}")
    return struct.unpack(f"{order}{n}f", body[: 4 * n])


def compare(a, b, edge):
    """Share of hit pixels (of either picture) that only one hits, in %, and the
    median depth difference where both hit, in units of `edge`."""
    hit = sum(1 for x, y in zip(a, b) if math.isfinite(x) or math.isfinite(y))
    only = sum(1 for x, y in zip(a, b) if math.isfinite(x) != math.isfinite(y))
    both = [abs(x - y) / edge for x, y in zip(a, b) if math.isfinite(x) and math.isfinite(y)]
    return (100.0 * only / hit if hit else 0.0), (statistics.median(both) if both else float("nan"))


def fmt(v):
    return ",".join(repr(float(x)) for x in v)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("shallow", help="the shallow octree (.svo)")
    p.add_argument("deep", help="the deep octree of the same mesh (.svo)")
    p.add_argument("--distances", default="1,1.5,2,2.5,3", help="eye distances, as factors of the camera's")
    p.add_argument("--algos", default="packet-fast", help="traversals, comma-separated")
    p.add_argument("--lod", default="1", help="the --lod factor")
    add_frame_options(p)
    a = parse(p)
    for path in (a.shallow, a.deep):
        if not os.path.isfile(path):
            sys.exit(f"{path}: no such file")
    try:
        distances = [float(x) for x in a.distances.split(",")]
        fov = float(a.fov)
    except ValueError:
        sys.exit(f"--distances {a.distances} / --fov {a.fov}: not numbers")
    if not distances or not all(math.isfinite(f) and f > 0 for f in distances):
        sys.exit(f"--distances {a.distances}: factors above 0")
    algos = a.algos.split(",")

    infos = [json_line(run([a.svocast, "info", path, "--json"]), path) for path in (a.shallow, a.deep)]
    if infos[0]["root_min"] != infos[1]["root_min"] or infos[0]["root_size"] != infos[1]["root_size"]:
        sys.exit(f"{a.shallow} and {a.deep} have different root cubes: not one mesh's octrees")
    shallow_levels, deep_levels = infos[0]["levels"], infos[1]["levels"]
    edge = infos[0]["root_size"] / 2**shallow_levels
    scratch = tempfile.mkdtemp(prefix="lod_cost.")
    picture = os.path.join(scratch, "render.png")
    size = ["--width", str(a.width), "--height", str(a.height), "--fov", a.fov]
    if a.eye:
        eye, target = vector(a.eye, "--eye"), vector(a.target, "--target")
    else:
        rec = json_line(run([a.svocast, "render", a.shallow, "--json", "-o", picture] + size + ["--frames", "1"]), a.svocast)
        eye, target = rec["eye"], rec["target"]
    print(f"{a.shallow} ({shallow_levels} levels) against {a.deep} ({deep_levels} levels) with --lod {a.lod}")
    print(f"camera at distance 1: --eye {fmt(eye)} --target {fmt(target)} --fov {a.fov}; {a.width}x{a.height}")

    rows = []
    try:
        for f in distances:
            at = [t + f * (e - t) for e, t in zip(eye, target)]
            camera = ["--eye", fmt(at), "--target", fmt(target)] + size
            footprint = math.dist(at, target) * 2 * math.tan(math.radians(fov) / 2) / a.height
            common = camera + ["--lod", a.lod, "--threads", str(a.threads), "-o", picture]
            depths = []
            for path in (a.shallow, a.deep):
                pfm = os.path.join(scratch, f"depth-{len(depths)}.pfm")
                run([a.svocast, "render", path, "--frames", "1", "--depth-out", pfm] + common)
                depths.append(read_pfm(pfm))
            only, median_depth = compare(depths[0], depths[1], edge)
            for algo in algos:
                ms = {a.shallow: [], a.deep: []}
                ratios = []
                for r in range(a.rounds):
                    order = (a.shallow, a.deep) if r % 2 == 0 else (a.deep, a.shallow)
                    for path in order:
                        cmd = [a.svocast, "render", path, "--json", "--algo", algo, "--frames", str(a.frames)]
                        ms[path].append(json_line(run(cmd + common), a.svocast)["median_ms"])
                    ratios.append(ms[a.deep][-1] / ms[a.shallow][-1])
                    print(
                        f"distance {f:g}, {algo}, round {r + 1}: {ms[a.shallow][-1]:.2f} against"
                        f" {ms[a.deep][-1]:.2f} ms, {ratios[-1]:.2f}x",
                        flush=True,
                    )
                rows.append((f, edge / footprint, algo, ms[a.shallow], ms[a.deep], ratios, only, median_depth))
    finally:
        for name in os.listdir(scratch):
            os.remove(os.path.join(scratch, name))
        os.rmdir(scratch)

    print()
    print(f"| distance | {shallow_levels}-level leaf | traversal | {shallow_levels} levels, ms | {deep_levels} levels, ms"
          f" | ratio (median, range) | hit in one only | median depth difference |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for f, px, algo, s, d, ratios, only, md in rows:
        print(
            f"| {f:g} | {px:.1f} px | {algo} | {statistics.median(s):.2f} | {statistics.median(d):.2f}"
            f" | {statistics.median(ratios):.2f}x ({min(ratios):.2f}-{max(ratios):.2f})"
            f" | {only:.2f} % | {md:.2f} leaf edges |"
        )


if __name__ == "__main__":
    main()
