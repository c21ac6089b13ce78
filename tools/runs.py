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
