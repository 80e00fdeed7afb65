#!/usr/bin/env python3
"""Checks that the Python package's build reuses the workspace's.

`./run python-setup` builds the Python package (python/, the workspace member ftc-python)
with maturin, which selects that package alone. It links what `cargo test --workspace
--release` built in target/ only where every package they share has the same features in
both builds (a package's hash follows its dependencies'). This compares
`cargo tree -e features` of the whole workspace (normal, dev and build dependencies: what
`cargo test --workspace` builds) with ftc-python's alone (normal and build) and exits 1
naming each shared package whose features differ, to be turned on in python/Cargo.toml.
"""
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def features(selection, edges):
    out = subprocess.run(
        ["cargo", "tree", "--locked", "-e", edges, "-f", "{p} {f}", "--prefix", "none"]
        + selection,
        cwd=ROOT, check=True, capture_output=True, text=True,
    ).stdout
    found = {}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) < 2 or "(" in parts[1]:
            continue
        name, version = parts[0], parts[1]
        rest = [p for p in parts[2:] if not p.startswith("(")]
        feats = frozenset(f for f in (rest[0].split(",") if rest else []) if f)
        # A package built for the host and for the target shows up twice: keep each set.
        found.setdefault(name, {}).setdefault(version, set()).add(feats)
    return found


def main():
    root = features(["--workspace"], "normal,dev,build")
    python = features(["-p", "ftc-python"], "normal,build")
    problems = []
    for name in sorted(set(root) & set(python)):
        # A version one side alone has (a dev-dependency's) is built for that side alone.
        common = root[name].keys() & python[name].keys()
        if not common:
            problems.append(
                f"{name}: versions {sorted(root[name])} in the workspace, {sorted(python[name])} in ftc-python")
            continue
        for version in sorted(common):
            r, p = root[name][version], python[name][version]
            if r != p:
                fmt = lambda s: " | ".join(",".join(sorted(x)) or "(none)" for x in sorted(s, key=sorted))
                problems.append(
                    f"{name} {version}: features {fmt(r)} in the workspace, {fmt(p)} in ftc-python alone "
                    "(turn the missing ones on in python/Cargo.toml)")
    if problems:
        print("shared_features: the workspace and ftc-python alone build these packages "
              "differently, so the Python package would compile the project a second time:",
              file=sys.stderr)
        for p in problems:
            print(f"  {p}", file=sys.stderr)
        sys.exit(1)
    shared = len(set(root) & set(python))
    print(f"shared_features: {shared} packages shared, the same features in the workspace's build and ftc-python's")


if __name__ == "__main__":
    main()
