"""``fvsafc show EXAMPLE``: a built-in example written out as an experiment file (a template)."""

from __future__ import annotations

import argparse

from fvsafc.cli import _args

NAME = "show"
HELP = "print a built-in example as a complete experiment file, a template for your own plant"


def register(p: argparse.ArgumentParser) -> None:
    """Add the arguments of ``fvsafc show``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser.
    """
    from fvsafc.examples.registry import EXAMPLE_NAMES, EXAMPLES

    variants = list(dict.fromkeys(v for ex in EXAMPLES.values() for v in ex.variants))
    p.add_argument("example", metavar="EXAMPLE", choices=EXAMPLE_NAMES,
                   help=f"a built-in example: {', '.join(EXAMPLE_NAMES)}")
    p.add_argument("--variant", default="nominal", choices=variants,
                   help="Example 1 scenario (Figs. 2-4) (default: %(default)s)")
    p.add_argument("--save", metavar="FILE", default=None, type=_args.path,
                   help="write the file there instead of printing it (an existing file is "
                        "kept: it may hold your edits; --force overwrites it)")
    p.add_argument("--force", action="store_true",
                   help="with --save: overwrite an existing file")


def run(args: argparse.Namespace) -> int:
    """Run ``fvsafc show``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        Exit status 0.
    """
    from fvsafc.common.files import write_text_atomic
    from fvsafc.examples.registry import EXAMPLES
    from fvsafc.experiments.subject import example_document
    from fvsafc.experiments.toml_writer import dumps_toml

    spec = EXAMPLES[args.example]
    if args.variant not in spec.variants:
        raise _args.UsageError(f"--variant {args.variant!r}: not a variant of {args.example} "
                               f"(its variants: {', '.join(spec.variants)})")
    out = _args.output_file("--save", args.save) if args.save else None
    if args.force and out is None:
        raise _args.UsageError("--force overwrites the file of --save; add --save FILE")
    if out is not None and out.exists() and not args.force:
        # A template is written to be edited: writing it again over the same path would
        # silently undo the edits.
        raise _args.UsageError(f"--save {str(args.save)!r}: the file exists (it may hold your "
                               f"edits); give another name, or add --force to overwrite it")
    header = (f"# {spec.description}\n# `fvsafc show {args.example}"
              + (f" --variant {args.variant}" if args.variant != "nominal" else "")
              + "`: the built-in example as an experiment file (docs/experiment-files.md).\n"
              "# Edit f, g, tau, d, x0, the references and the gains to study your own "
              "plant.\n")
    text = header + dumps_toml(example_document(args.example, args.variant))
    if out is None:
        print(text, end="")
    else:
        write_text_atomic(out, text)
        print(f"wrote {out}")
    return 0
