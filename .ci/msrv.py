#!/usr/bin/env python3
"""The MSRV check: the workspace's `rust-version` is at least what the build needs.

This machine (and CI) has one toolchain, so the MSRV cannot be checked by
building with the old compiler. Two checks stand in for it: clippy's
`incompatible_msrv` lint (denied in `[workspace.lints]`) flags std APIs newer
than `rust-version` in our code, and this script flags locked dependencies
that need a newer rustc than the workspace declares.

It reads `cargo metadata` for the host platform, walks the resolved graph
from the workspace members (normal, build and dev dependencies: the tests
and benches build too), and fails when
- a member does not declare a `rust-version` (each inherits the
  workspace's with `rust-version.workspace = true`), or declares another, or
- a dependency in the build declares a `rust-version` above it.
It prints the floor: the highest `rust-version` in the build.
"""

import json
import pathlib
import subprocess
import sys
import tomllib


def version(text):
    """`1.85` or `1.85.0` as a comparable tuple of three numbers."""
    parts = [int(p) for p in text.split(".")]
    return tuple(parts + [0] * (3 - len(parts)))


def show(v):
    return ".".join(str(p) for p in v)


def host_triple():
    out = subprocess.run(["rustc", "-vV"], check=True, capture_output=True, text=True).stdout
    for line in out.splitlines():
        if line.startswith("host: "):
            return line[len("host: "):]
    sys.exit("msrv: no host line in `rustc -vV`")


def main():
    root = pathlib.Path(__file__).resolve().parent.parent
    manifest = tomllib.loads((root / "Cargo.toml").read_text())
    declared_text = manifest.get("workspace", {}).get("package", {}).get("rust-version")
    if declared_text is None:
        sys.exit("msrv: the workspace declares no [workspace.package] rust-version")
    declared = version(declared_text)

    meta = json.loads(
        subprocess.run(
            ["cargo", "metadata", "--format-version", "1", "--locked",
             "--filter-platform", host_triple()],
            cwd=root, check=True, capture_output=True, text=True,
        ).stdout
    )
    packages = {p["id"]: p for p in meta["packages"]}
    nodes = {n["id"]: n for n in meta["resolve"]["nodes"]}
    members = set(meta["workspace_members"])

    problems = []
    for m in sorted(members, key=lambda i: packages[i]["name"]):
        rv = packages[m]["rust_version"]
        if rv is None:
            problems.append(f"member {packages[m]['name']} declares no rust-version")
        elif version(rv) != declared:
            problems.append(f"member {packages[m]['name']} declares rust-version {rv}, "
                            f"the workspace {declared_text}")

    # Everything reachable from the members: dev and build dependencies too.
    seen, todo = set(), list(members)
    while todo:
        i = todo.pop()
        if i in seen:
            continue
        seen.add(i)
        todo.extend(d["pkg"] for d in nodes[i]["deps"])

    floor, needs = (0, 0, 0), []
    for i in seen - members:
        p = packages[i]
        if p["rust_version"] is None:
            continue
        v = version(p["rust_version"])
        floor = max(floor, v)
        if v > declared:
            needs.append((v, p["name"], p["version"]))
    for v, name, ver in sorted(needs, reverse=True):
        problems.append(f"{name} {ver} needs rustc {show(v)}")

    print(f"msrv: workspace rust-version {declared_text}; "
          f"the highest rust-version among {len(seen - members)} locked dependencies "
          f"in the build is {show(floor)}")
    if problems:
        for line in problems:
            print(f"msrv: {line}", file=sys.stderr)
        sys.exit(f"msrv: rust-version {declared_text} is not honest")


if __name__ == "__main__":
    main()
