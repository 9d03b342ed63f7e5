"""Where a printed table came from: the commit of the code that made it."""

import subprocess

from nauts_drake.shipped import CheckoutRoot


def CodeVersion() -> str:
    """The checkout's short commit hash, with "+dirty" when tracked files differ from it, or
    "unknown" outside a git checkout (an installed wheel, git missing)."""
    root = CheckoutRoot()
    if root is None:
        return "unknown"
    try:
        commit = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"],
                                capture_output=True, text=True, timeout=10)
        if commit.returncode != 0:
            return "unknown"
        dirty = subprocess.run(["git", "-C", str(root), "diff", "--quiet", "HEAD", "--"],
                               capture_output=True, timeout=10).returncode != 0
    except (OSError, subprocess.TimeoutExpired):
        return "unknown"
    return commit.stdout.strip() + ("+dirty" if dirty else "")
