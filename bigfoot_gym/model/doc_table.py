"""The parameter table of ``docs/model.md``, generated from :class:`BigFootParams`.

The table lists every field of the dataclass with its default, unit, range (or allowed values),
provenance and description, all read from the field metadata, so the documentation cannot drift
from the code. It lives between two marker comments in ``docs/model.md``;
``python -m bigfoot_gym.model.doc_table`` rewrites that block in place, and ``--check`` only
reports (exit status 1) whether the committed block differs from the generated one.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from bigfoot_gym.model.params import BigFootParams

__all__ = ["BEGIN", "END", "MODEL_DOC", "main", "parameter_table", "replace_block"]

#: The documentation page that holds the table (in a source checkout).
MODEL_DOC = Path(__file__).resolve().parents[2] / "docs" / "model.md"
#: Marker lines around the generated block.
BEGIN = (
    "<!-- BEGIN parameter table: generated from BigFootParams by "
    "`python -m bigfoot_gym.model.doc_table`; do not edit by hand -->"
)
END = "<!-- END parameter table -->"

#: Significant digits of the values and bounds in the table.
DIGITS = 4


def _number(x: float) -> str:
    """A number with `DIGITS` significant digits, in scientific notation outside [0.1, 1000)."""
    if x == 0.0:
        return "0"
    if math.isinf(x):
        return "∞" if x > 0 else "−∞"
    if 0.1 <= abs(x) < 1000.0:
        return f"{x:.{DIGITS}g}"
    mantissa, exponent = f"{x:.{DIGITS - 1}e}".split("e")
    mantissa = mantissa.rstrip("0").rstrip(".")
    return f"{mantissa}e{int(exponent)}"


def _text(s: str) -> str:
    """Metadata text as Markdown: products and squares typeset, table pipes escaped."""
    return s.replace("^2", "²").replace("*", "·").replace("|", "\\|")


def parameter_table(params: BigFootParams | None = None) -> str:
    """The Markdown table of every parameter field, without the markers.

    Args:
        params: Instance whose values are listed; the defaults when omitted.

    Returns:
        The table, one row per field in declaration order, ending with a newline.
    """
    lines = [
        "| name | default | unit | range / allowed | provenance | meaning |",
        "|---|---|---|---|---|---|",
    ]
    for row in BigFootParams.describe(params):
        if row["allowed"] is None:
            value = _number(row["value"])
            opening = "(" if row["positive"] else "["
            admissible = f"{opening}{_number(row['min'])}, {_number(row['max'])}]"
        else:
            value = row["value"]
            admissible = " / ".join(row["allowed"])
        cells = [
            f"`{row['name']}`",
            value,
            _text(row["unit"]),
            admissible,
            row["provenance"],
            _text(row["doc"]),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def replace_block(text: str, table: str) -> str:
    """``text`` with the block between `BEGIN` and `END` replaced by ``table``.

    Raises:
        ValueError: If the markers are missing, repeated or out of order.
    """
    if text.count(BEGIN) != 1 or text.count(END) != 1:
        raise ValueError(f"expected exactly one {BEGIN!r} and one {END!r} line")
    head, rest = text.split(BEGIN, 1)
    old, tail = rest.split(END, 1)
    if not old.startswith("\n"):
        raise ValueError(f"{BEGIN!r} must end its line")
    return f"{head}{BEGIN}\n{table}{END}{tail}"


def main(argv: list[str] | None = None) -> int:
    """Rewrite (or, with ``--check``, verify) the parameter table of ``docs/model.md``.

    Returns:
        0 when the file is (now) up to date; 1 with ``--check`` when it is stale.
    """
    parser = argparse.ArgumentParser(
        prog="python -m bigfoot_gym.model.doc_table", description=__doc__.splitlines()[0]
    )
    parser.add_argument("path", nargs="?", type=Path, default=MODEL_DOC, help="the page to update")
    parser.add_argument(
        "--check", action="store_true", help="change nothing; exit 1 if the table is stale"
    )
    args = parser.parse_args(argv)
    text = args.path.read_text()
    new = replace_block(text, parameter_table())
    if new == text:
        print(f"{args.path}: parameter table up to date")
        return 0
    if args.check:
        print(f"{args.path}: parameter table is stale; run `python -m bigfoot_gym.model.doc_table`")
        return 1
    args.path.write_text(new)
    print(f"{args.path}: parameter table rewritten")
    return 0


if __name__ == "__main__":
    sys.exit(main())
