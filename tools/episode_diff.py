#!/usr/bin/env python3
"""Compares two suite output folders episode by episode, latencies aside.

A refactor or a speed-up must keep every episode: run the same suite with the
old and the new binary into two folders, then

    python3 tools/episode_diff.py OLD_OUT NEW_OUT

prints how many episodes differ (and the first fields that do) and exits
non-zero when any does or when an episode is missing from either side. The
wall-clock fields (`*_ms`, `*latency*`, the shield's `check_ms`) are left out:
they measure the machine, not the episode. Standard library only.
"""

import json
import os
import sys

# Keys whose values are wall-clock measurements.
TIMING_KEYS = ("latency", "_ms")


def without_timings(value):
    """The value with every wall-clock field removed, recursively."""
    if isinstance(value, dict):
        return {
            k: without_timings(v)
            for k, v in value.items()
            if not any(t in k for t in TIMING_KEYS)
        }
    if isinstance(value, list):
        return [without_timings(v) for v in value]
    return value


def episode_files(out):
    """Episode files under `out`/episodes, relative to `out`."""
    root = os.path.join(out, "episodes")
    if not os.path.isdir(root):
        sys.exit(f"error: {out}: no episodes/ folder (not a suite output folder)")
    found = set()
    for folder, _, files in os.walk(root):
        for f in files:
            if f.endswith(".json"):
                found.add(os.path.relpath(os.path.join(folder, f), out))
    return found


def load(path):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, json.JSONDecodeError) as e:
        sys.exit(f"error: {path}: {e}")


def main(argv):
    if len(argv) != 3:
        sys.exit(__doc__)
    old, new = argv[1], argv[2]
    a, b = episode_files(old), episode_files(new)
    problems = [f"only in {old}: {p}" for p in sorted(a - b)]
    problems += [f"only in {new}: {p}" for p in sorted(b - a)]
    differ = 0
    for rel in sorted(a & b):
        x = without_timings(load(os.path.join(old, rel)))
        y = without_timings(load(os.path.join(new, rel)))
        if x != y:
            differ += 1
            if differ <= 5:
                fields = [k for k in sorted(set(x) | set(y)) if x.get(k) != y.get(k)]
                problems.append(f"differs: {rel}: {', '.join(fields)}")
    for p in problems:
        print(p)
    print(f"{len(a & b)} episodes compared, {differ} differ, {len(a ^ b)} missing")
    return 1 if differ or a ^ b else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
