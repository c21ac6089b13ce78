#!/usr/bin/env python3
"""A streaming soak of `svocast view`: a script of random camera jumps, and a
checker of the frame log it leaves (issue 15 point 5). Python 3.8+, standard
library only.

    tools/soak.py script MODEL.svo -o soak.txt [--seconds 600] [--frame-ms 40] [--seed 1]
    svocast view MODEL.svo --memory-budget 64 --width 320 --height 240 \
        --min-frame-ms 40 --script soak.txt --frame-log soak.csv
    tools/soak.py check soak.csv [--budget-mb 64] [--warmup 60] [--stall-ms 100]

`script` reads the model's root cube from `svocast info --json` and writes
seeded random jumps (`camera EYE TARGET`, then a few frames) around and into
it: far views of the whole model (1.5 to 4 cube edges from its centre),
middle distances (0.5 to 1.5), and eyes inside the cube looking any way, where
the surface is close and the level of detail asks for the deepest pages. It
writes frames enough for --seconds at --frame-ms a frame; run the viewer with
`--min-frame-ms` at that value, so no frame is shorter and the run lasts at
least that long.

`check` reads the `--frame-log` CSV and reports, leaving out frame 0 (it maps
the window):

* resident node data against the budget, every frame;
* the process's RSS after the warm-up (--warmup seconds and, when streaming,
  until the page pools first fill): min, median, max, and the least-squares
  slope in MB per minute;
* frame time (frame_ms, pacing included) median, p99, max;
* stalls, two kinds, each against --stall-ms:
  - a *wait stall*: a frame whose render thread spent longer than --stall-ms
    on anything but its own work and pacing, that is frame_ms minus
    trace_ms, shade_ms, lod_ms (casting, shading, the LOD's nearest hit) and
    pace_ms (sleeping to --min-frame-ms); its cause is the largest of the
    rest: input, snapshot (taking the loader's published page table),
    handoff (the request to the loader, its figures), present, script;
  - a *long frame*: frame_ms over --stall-ms, whatever the cause; its cause
    is the frame's largest phase.

It exits 1 if resident data ever exceeds the budget, if there is a wait stall,
or if the RSS slope after the warm-up exceeds --max-rss-slope MB/min.
"""

import argparse
import csv
import json
import math
import random
import statistics
import subprocess
import sys

# The render's own work, and its pacing; every other phase is a wait.
WORK = ("trace_ms", "shade_ms", "lod_ms")
PACE = "pace_ms"
PHASES = (
    "input_ms",
    "snapshot_ms",
    "trace_ms",
    "shade_ms",
    "lod_ms",
    "handoff_ms",
    "present_ms",
    "pace_ms",
    "script_ms",
)
WAITS = tuple(p for p in PHASES if p not in WORK and p != PACE)


def unit(rng):
    """A uniformly random unit vector."""
    while True:
        v = [rng.uniform(-1, 1) for _ in range(3)]
        n = math.sqrt(sum(c * c for c in v))
        if 1e-3 < n <= 1:
            return [c / n for c in v]


def point(v):
    return ",".join(f"{c:.5g}" for c in v)


def jump(rng, lo, size):
    """One jump: (kind, eye, target)."""
    centre = [c + size / 2 for c in lo]
    near = lambda spread: [c + rng.uniform(-spread, spread) * size for c in centre]
    r = rng.random()
    if r < 0.25:
        kind, d, target = "far", rng.uniform(1.5, 4.0), near(0.15)
    elif r < 0.6:
        kind, d, target = "mid", rng.uniform(0.5, 1.5), near(0.3)
    else:
        # Inside the root cube, looking any way: the surface is near.
        eye = near(0.45)
        target = [e + 0.1 * size * u for e, u in zip(eye, unit(rng))]
        return "inside", eye, target
    eye = [t + d * size * u for t, u in zip(target, unit(rng))]
    return kind, eye, target


def root_cube(svocast, model):
    """The model's root cube (min corner, edge) from `svocast info --json`;
    exits with svocast's own message if it cannot be read."""
    try:
        run = subprocess.run([svocast, "info", "--json", model], capture_output=True, text=True)
    except OSError as e:
        sys.exit(f"{svocast}: {e.strerror} (give the binary with --svocast)")
    if run.returncode != 0:
        sys.exit(run.stderr.strip() or f"{svocast} info {model}: exit {run.returncode}")
    info = json.loads(run.stdout.strip().splitlines()[-1])
    return info["root_min"], info["root_size"]


def cmd_script(a):
    lo, size = root_cube(a.svocast, a.model)
    rng = random.Random(a.seed)
    want = math.ceil(a.seconds * 1000 / a.frame_ms)
    lines = [
        f"# svocast soak: {a.model}, seed {a.seed}, {want} frames: at least {a.seconds} s",
        f"# at --min-frame-ms {a.frame_ms}; written by tools/soak.py",
    ]
    frames, kinds = 0, {}
    while frames < want:
        kind, eye, target = jump(rng, lo, size)
        # Mostly a few frames, now and then long enough for loading to settle.
        n = rng.randint(2, 10) if rng.random() < 0.7 else rng.randint(20, 75)
        n = min(n, want - frames)
        lines += [f"camera {point(eye)} {point(target)}  # {kind}", f"frames {n}"]
        frames += n
        kinds[kind] = kinds.get(kind, 0) + 1
    lines.append("quit")
    with open(a.output, "w") as f:
        f.write("\n".join(lines) + "\n")
    jumps = sum(kinds.values())
    print(
        f"wrote {a.output}: {jumps} jumps ({', '.join(f'{v} {k}' for k, v in sorted(kinds.items()))}), "
        f"{frames} frames"
    )
    print(
        f"run: svocast view {a.model} --width 320 --height 240 --memory-budget 64 "
        f"--min-frame-ms {a.frame_ms} --script {a.output} --frame-log soak.csv"
    )


def percentile(v, q):
    """Nearest rank, as the viewer's summary takes it."""
    s = sorted(v)
    return s[max(1, min(len(s), math.ceil(q * len(s)))) - 1]


def slope(xs, ys):
    mx, my = statistics.fmean(xs), statistics.fmean(ys)
    sxx = sum((x - mx) ** 2 for x in xs)
    return sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx if sxx else 0.0


def num(row, name):
    v = row.get(name, "")
    return float(v) if v not in ("", None) else None


def cmd_check(a):
    with open(a.log, newline="") as f:
        rows = list(csv.DictReader(f))
    if len(rows) < 2:
        sys.exit(f"{a.log}: {len(rows)} frames: nothing to check")
    last = rows[-1]
    duration = num(last, "t_s") + num(last, "frame_ms") / 1e3
    body = rows[1:]
    fails = []
    print(f"{a.log}: {len(rows)} frames in {duration:.1f} s ({len(rows) / duration:.1f} fps); frame 0 left out below")

    res = [(num(r, "resident_bytes"), r) for r in rows if num(r, "resident_bytes") is not None]
    if res:
        budget = a.budget_mb * 1e6 if a.budget_mb else num(rows[0], "budget_bytes")
        pools = max(num(r, "budget_bytes") for r in rows)
        top, at = max(res, key=lambda x: x[0])
        over = sum(1 for v, _ in res if v > budget)
        print(
            f"resident: max {top / 1e6:.2f} MB (frame {at['frame']}) of a {budget / 1e6:.2f} MB budget "
            f"(pools {pools / 1e6:.2f} MB); {over} frames over"
        )
        if over:
            fails.append(f"{over} frames over the budget")
    else:
        print("resident: not logged (not streaming)")

    # The warm-up lasts --warmup seconds and, when streaming, until the page
    # pools first fill (resident data within 1 % of its most): until then the
    # process is still allocating the budget it was given, which is growth by
    # design, not a leak.
    warmup = a.warmup
    if res:
        filled = next(num(r, "t_s") for v, r in res if v >= 0.99 * top)
        if filled > warmup:
            warmup = filled
            print(f"warm-up: {a.warmup:g} s, and until the pools filled at {filled:.1f} s")
    rss = [(num(r, "t_s"), num(r, "rss_bytes") / 1e6) for r in rows if num(r, "rss_bytes") is not None]
    warm = [(t, m) for t, m in rss if t >= warmup]
    if len(warm) >= 2:
        ms = [m for _, m in warm]
        k = slope([t / 60 for t, _ in warm], ms)
        print(
            f"rss: {rss[0][1]:.1f} MB at the first frame; after {warmup:g} s ({len(warm)} frames): "
            f"min {min(ms):.1f}, median {statistics.median(ms):.1f}, max {max(ms):.1f} MB; "
            f"slope {k:+.3f} MB/min; last {ms[-1]:.1f} MB"
        )
        if k > a.max_rss_slope:
            fails.append(f"rss grows {k:.3f} MB/min after the warm-up")
    else:
        print(f"rss: not logged, or fewer than 2 frames after {warmup:g} s")

    ft = [num(r, "frame_ms") for r in body]
    work = [ft_ - num(r, PACE) for ft_, r in zip(ft, body)]
    trace = [num(r, "trace_ms") for r in body]
    print(
        f"frame time: median {statistics.median(ft):.2f}, p99 {percentile(ft, 0.99):.2f}, max {max(ft):.2f} ms; "
        f"without pacing median {statistics.median(work):.2f}, p99 {percentile(work, 0.99):.2f}, "
        f"max {max(work):.2f} ms; trace median {statistics.median(trace):.2f}, "
        f"p99 {percentile(trace, 0.99):.2f}, max {max(trace):.2f} ms"
    )
    for w in WAITS:
        v = [num(r, w) for r in body]
        print(f"  {w}: median {statistics.median(v):.3f}, p99 {percentile(v, 0.99):.3f}, max {max(v):.3f}")

    def largest(r, names):
        return max(names, key=lambda p: num(r, p))

    waits = []
    for r in body:
        waited = num(r, "frame_ms") - sum(num(r, p) for p in WORK) - num(r, PACE)
        if waited > a.stall_ms:
            waits.append((waited, largest(r, WAITS), r))
    longs = [(num(r, "frame_ms"), largest(r, PHASES), r) for r in body if num(r, "frame_ms") > a.stall_ms]

    def by_cause(items):
        c = {}
        for _, cause, _ in items:
            c[cause] = c.get(cause, 0) + 1
        return ", ".join(f"{v} {k}" for k, v in sorted(c.items(), key=lambda x: -x[1])) or "none"

    print(f"wait stalls (> {a.stall_ms:g} ms waiting on anything but casting and pacing): {len(waits)} ({by_cause(waits)})")
    print(f"long frames (frame_ms > {a.stall_ms:g}): {len(longs)} ({by_cause(longs)})")
    for ms_, cause, r in sorted(longs, key=lambda x: -x[0])[: a.show]:
        phases = " ".join(f"{p[:-3]} {num(r, p):.1f}" for p in PHASES if num(r, p) >= 1)
        print(f"  frame {r['frame']} at {num(r, 't_s'):.1f} s: {ms_:.1f} ms, mostly {cause[:-3]}: {phases}")
    if waits:
        fails.append(f"{len(waits)} wait stalls")

    print("FAIL: " + "; ".join(fails) if fails else "PASS")
    return 1 if fails else 0


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("script", help="write a script of random camera jumps")
    s.add_argument("model", help="the .svo to soak (its root cube places the jumps)")
    s.add_argument("-o", "--output", required=True)
    s.add_argument("--seconds", type=float, default=600)
    s.add_argument("--frame-ms", type=int, default=40, help="the --min-frame-ms the viewer will run at")
    s.add_argument("--seed", type=int, default=1)
    s.add_argument("--svocast", default="target/release/svocast")
    c = sub.add_parser("check", help="check a --frame-log CSV")
    c.add_argument("log")
    c.add_argument("--budget-mb", type=float, help="the --memory-budget given [default: the pools' size, logged]")
    c.add_argument("--warmup", type=float, default=60, help="seconds left out of the RSS figures")
    c.add_argument("--stall-ms", type=float, default=100)
    c.add_argument("--max-rss-slope", type=float, default=0.1, help="MB/min")
    c.add_argument("--show", type=int, default=10, help="long frames to list")
    a = p.parse_args()
    sys.exit(cmd_script(a) if a.cmd == "script" else cmd_check(a))


if __name__ == "__main__":
    main()
