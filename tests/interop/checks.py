"""What the interop scripts (check.py, blender_check.py) share: the tally of checks and
running the handpose binary under test (`HANDPOSE`, set by the script from its argv)."""

import subprocess

HANDPOSE = None
failures = []
passes = 0


def check(cond, what):
    """Counts and prints one check."""
    global passes
    if cond:
        passes += 1
        print(f"  ok    {what}")
    else:
        failures.append(what)
        print(f"  FAIL  {what}")


def hp(*args, cwd=None):
    """Runs `handpose ARGS -q`; raises with its stderr when it fails."""
    r = subprocess.run([str(HANDPOSE), *map(str, args), "-q"], cwd=cwd,
                       capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"handpose {' '.join(map(str, args))}: {r.stderr.strip()}")
    return r


def summary(name):
    """Prints the tally as `NAME: N checks passed, M failed` and the failures; the exit code."""
    print(f"\n{name}: {passes} checks passed, {len(failures)} failed")
    for f in failures:
        print(f"  failed: {f}")
    return 1 if failures else 0
