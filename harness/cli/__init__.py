"""``python -m harness COMMAND ...``: the project's command line.

Each step of the pipeline registers its own subcommand from the package that
owns it (``register(subparsers)`` in the module named in ``COMMANDS``), so
this file holds only the dispatch and the error policy: bad input is one
line on stderr and exit code 2, never a traceback.
"""
from __future__ import annotations

import argparse
import importlib
import sys

from core.errors import USER_ERRORS

#: subcommand modules, in the order of the pipeline; a module that does not
#: exist yet simply contributes no command
COMMANDS = [
    "harness.cli.lens",      # lens: inspect / convert lens files
    "harness.cli.render",            # render
    "harness.cli.calibrate",           # calibrate
    "harness.cli.correct",   # correct
    "harness.cli.run",    # run, report, check
    "harness.cli.view",   # view: the live viewer
]


#: the command names each module registers, so that ``python -m harness CMD`` imports only
#: CMD's module (the others pull in scipy, the solvers, the renderer: half a second)
COMMAND_MODULES = {"lens": "harness.cli.lens", "render": "harness.cli.render",
                   "calibrate": "harness.cli.calibrate", "correct": "harness.cli.correct",
                   "run": "harness.cli.run", "report": "harness.cli.run", "check": "harness.cli.run",
                   "view": "harness.cli.view"}


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """``(default: X)`` after an option's help only where it says something: not for a default of
    None or False, nor where the help already gives its default in its own words."""

    def _get_help_string(self, action):
        text = action.help or ""
        if action.default is None or action.default is False or action.default == argparse.SUPPRESS \
                or "default" in text:
            return text
        return super()._get_help_string(action)


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2 (argparse prints usage too; keep it short)
        self.exit(2, f"error: {self.prog}: {message}\n")


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The command line's parser: every subcommand, or only ``command``'s module when it is known."""
    p = _Parser(prog="python -m harness",
                description="Fisheye correction measured against ground truth: render fisheye "
                            "images with exact truth, recover the lens, correct, measure, report.")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    only = COMMAND_MODULES.get(command)
    for modname in COMMANDS if only is None else [only]:
        try:
            mod = importlib.import_module(modname)
        except ModuleNotFoundError as e:
            if e.name and modname.startswith(e.name):
                continue
            raise
        mod.register(sub)
    return p


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(argv[0] if argv else None)
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        rc = args.func(args)
    except USER_ERRORS as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    return int(rc or 0)


if __name__ == "__main__":
    sys.exit(main())
