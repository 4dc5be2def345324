"""Upgrade version-1 bundles to version 2 without re-exporting: the graphs stay byte for byte.

    python -m hypergoal.export.upgrade BUNDLE [BUNDLE ...] [--sign KEY]

Version 1 kept the graphs' sha256 in the manifest's ``files`` section, which left the manifest itself uncovered.
This checks those digests, drops the section, validates the manifest against the version-2 schema and seals the
folder with ``SHA256SUMS`` over every file (signed with ``--sign``). A bundle that fails a check is left untouched.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import yaml

from hypergoal.cli_util import run_cli
from hypergoal.digests import sha256_file
from hypergoal.manifest import MANIFEST_NAME, BundleError, read_manifest, validate_manifest, write_manifest


def upgrade(folder: Path, sign_key: Path | None = None) -> bool:
    """Upgrade ``folder`` in place; False when it already is a version-2 bundle."""
    path = folder / MANIFEST_NAME
    raw = yaml.safe_load(path.read_text()) if path.is_file() else None
    if not isinstance(raw, dict):
        raise BundleError(f"{folder} has no readable {MANIFEST_NAME}; give a bundle folder.")
    if raw.get("format_version") != 1:
        read_manifest(folder)
        return False
    files = raw.pop("files", None) or {}
    for name, expected in files.items():
        if not (folder / name).is_file() or sha256_file(folder / name) != expected:
            raise BundleError(f"{folder / name} does not match the sha256 its version-1 manifest records; copy the "
                              f"bundle again before upgrading it.")
    content = {k: v for k, v in raw.items() if k not in ("format", "format_version")}
    validate_manifest({**raw, "format_version": 2}, str(path))
    write_manifest(folder, content, sign_key=sign_key)
    read_manifest(folder)
    return True


def _main(argv: list[str] | None) -> int:
    p = argparse.ArgumentParser(prog="python -m hypergoal.export.upgrade", description=__doc__.splitlines()[0])
    p.add_argument("bundles", nargs="+", type=Path, help="bundle folders to upgrade in place")
    p.add_argument("--sign", type=Path, default=None, help="Ed25519 private key (PEM) to sign the digest list with")
    args = p.parse_args(argv)
    for folder in args.bundles:
        print(f"{folder}: {'upgraded to version 2' if upgrade(folder, args.sign) else 'already version 2'}")
    return 0


def main(argv: list[str] | None = None) -> int:
    return run_cli(_main, argv)


if __name__ == "__main__":
    sys.exit(main())
