"""Same-run comparison of `profile_step` builds: each round runs every build once (the order
reversed every other round), so the host's drift falls on all alike; reports each build's
median rate and the median of its per-round ratio to the first build.

Build an older version beside this one, then compare (the first build is the reference):

    git worktree add ../base 81ffce3
    (cd ../base && cargo build --release -p vertex-core --example profile_step)
    cargo build --release -p vertex-core --example profile_step
    python benchmarks/compare_builds.py ../base/target/release/examples/profile_step \\
        target/release/examples/profile_step --threads 2 --rounds 12
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

from scaling import run  # this folder's runner of profile_step


def rate(binary: str, threads: int, warmup: int, steps: int) -> float:
    """Wall rate (vertex-steps/s) of one `profile_step` run with noise only."""
    return run(Path(binary), threads, warmup, steps)[0][0]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("builds", nargs="+", help="profile_step binaries; the first is the reference")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--rounds", type=int, default=12)
    p.add_argument("--warmup", type=int, default=2000)
    p.add_argument("--steps", type=int, default=2000)
    a = p.parse_args()
    if len(set(a.builds)) != len(a.builds):
        p.error("builds: each binary once (copy a binary to compare it with itself)")
    rates: dict[str, list[float]] = {b: [] for b in a.builds}
    for r in range(a.rounds):
        for b in a.builds if r % 2 == 0 else a.builds[::-1]:
            rates[b].append(rate(b, a.threads, a.warmup, a.steps))
    ref = rates[a.builds[0]]
    for b in a.builds:
        ratio = statistics.median(x / y for x, y in zip(rates[b], ref))
        print(f"{b} ({a.threads} threads): median {statistics.median(rates[b]):.3e} vertex-steps/s, "
              f"median ratio to the first build {ratio:.3f}")


if __name__ == "__main__":
    main()
