"""What the measuring scripts beside this file share: running a command and
reading the JSON record that `svocast ... --json` and the Embree harness's
`--json` print as their last line of standard output. Python 3.8+, standard
library only."""

import json
import subprocess
import sys


def run(cmd):
    """Runs `cmd`, returning its standard output; exits with its error on failure."""
    try:
        p = subprocess.run(cmd, capture_output=True, text=True)
    except OSError as e:
        sys.exit(f"{cmd[0]}: cannot run it: {e.strerror}")
    if p.returncode != 0:
        tail = (p.stderr or p.stdout).strip().splitlines()[-3:]
        sys.exit(f"{' '.join(cmd)}: exit {p.returncode}\n" + "\n".join(tail))
    return p.stdout


def json_line(out, what):
    """The last line of `out` that is a JSON object: the command's record."""
    for line in reversed(out.splitlines()):
        line = line.strip()
        if line.startswith("{"):
            return json.loads(line)
    sys.exit(f"{what}: no JSON record in its output")


def add_frame_options(p):
    """The options of a timed `svocast render` run that every script takes:
    the binary, rounds, threads, frames, picture size and camera."""
    p.add_argument("--svocast", default="target/release/svocast")
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--frames", type=int, default=10)
    p.add_argument("--width", type=int, default=1024)
    p.add_argument("--height", type=int, default=768)
    p.add_argument("--eye")
    p.add_argument("--target")
    p.add_argument("--fov", default="40")


def parse(p, valued=("--eye", "--target")):
    """`p.parse_args()` of the command line, where the values of `valued` may
    start with a minus sign (a vector's first coordinate, or flags passed on),
    which argparse would take for an option."""
    argv = sys.argv[1:]
    for i in range(len(argv) - 1):
        if argv[i] in valued:
            argv[i : i + 2] = [f"{argv[i]}={argv[i + 1]}", ""]
    a = p.parse_args([x for x in argv if x != ""])
    if a.rounds < 1:
        sys.exit("--rounds: at least 1")
    if (a.eye is None) != (a.target is None):
        sys.exit("--eye and --target go together")
    return a
