"""Subcommands of ``ibm-solver``; each module exposes ``add_parser(subparsers)`` and ``run(args) -> int``.

The subparser's name is the module's name; ``ibm_solver.cli.main`` calls that module's ``run(args)``.
"""

import re

_ROLE = re.compile(r":(?:func|class|mod|meth|attr|data):`~?([^`]*)`")


def plain_text(doc: str | None) -> str:
    """A module docstring as plain help text: reST roles and literal quotes removed
    (``:func:`~a.b``` -> ``b``, double back-quotes -> nothing)."""
    if not doc:
        return ""
    text = _ROLE.sub(lambda m: m.group(1).rsplit(".", 1)[-1], doc)
    return text.replace("``", "")
