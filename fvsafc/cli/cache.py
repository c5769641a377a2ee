"""``fvsafc cache info|clear``: what the generated-module and numba cache holds, and emptying it."""

from __future__ import annotations

import argparse
import json

from fvsafc.cli._args import UsageError

NAME = "cache"
HELP = "show (info) or remove (clear) the generated modules and numba's compiled code"


def register(p: argparse.ArgumentParser) -> None:
    """Add the ``info`` and ``clear`` actions.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The ``cache`` subcommand's parser.

    Returns
    -------
    None
    """
    sub = p.add_subparsers(dest="action", metavar="ACTION", required=True)
    info = sub.add_parser("info", help="location, files and size per kind ($FVSAFC_CACHE_DIR)")
    info.add_argument("--json", action="store_true", help="print one JSON object")
    clear = sub.add_parser("clear", help="remove the generated modules, index files and "
                                         "compiled code (regenerated on the next run)")
    clear.add_argument("--all", action="store_true",
                       help="remove everything fvsafc wrote there (generated/, tuning "
                            "results too); other files in the folder are left")
    clear.add_argument("--json", action="store_true", help="print one JSON object")


def _size(n: int) -> str:
    for unit in ("B", "kB", "MB", "GB"):
        if n < 1000 or unit == "GB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1000
    return f"{n} B"  # pragma: no cover - the loop always returns


def run(args: argparse.Namespace) -> int:
    """Print the cache's contents or remove them.

    Parameters
    ----------
    args : argparse.Namespace
        ``action`` (``info`` or ``clear``), ``json`` and, for ``clear``, ``all``.

    Returns
    -------
    int
        Exit status 0.

    Raises
    ------
    UsageError
        If the cache directory (``$FVSAFC_CACHE_DIR``) is a file.
    """
    from fvsafc.codegen import loader

    root = loader.cache_root()
    if root.exists() and not root.is_dir():
        raise UsageError(f"FVSAFC_CACHE_DIR {str(root)!r}: is a file, not a folder")
    if args.action == "info":
        info = loader.cache_info()
        if args.json:
            print(json.dumps(info))
            return 0
        state = "" if info["exists"] else " (does not exist)"
        print(f"cache {info['location']}{state}: {info['files']} files, {_size(info['bytes'])}")
        for kind, entry in info["kinds"].items():
            print(f"  {kind:<10} {entry['files']:>6} files {_size(entry['bytes']):>10}  "
                  f"{entry['description']}")
        return 0
    out = loader.clear_cache(["all"] if args.all else None)
    if args.json:
        print(json.dumps(out))
        return 0
    if not out["files"]:
        print(f"cache {out['location']}: nothing to remove")
        return 0
    print(f"removed {out['files']} files ({_size(out['bytes'])}) from {out['location']}:")
    for kind, entry in out["removed"].items():
        print(f"  {kind:<10} {entry['files']:>6} files {_size(entry['bytes']):>10}")
    return 0
