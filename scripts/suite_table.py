"""Print (or write into docs/suite.md) the scorecard tables of a suite.json (``actuator-bench suite``).

    actuator-bench suite --out runs/suite
    python scripts/suite_table.py runs/suite/suite.json [--write docs/suite.md]

``--write PAGE`` replaces the block between the markers of
:data:`actuator_bench.outputs.report.MARKDOWN_BEGIN` and ``MARKDOWN_END`` in PAGE; without it the tables
go to stdout.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from actuator_bench.outputs.report import markdown_tables, replace_markdown_block


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("suite_json", type=Path)
    p.add_argument("--write", type=Path, default=None, metavar="PAGE", help="replace the marked block of PAGE")
    args = p.parse_args(argv)
    block = markdown_tables(json.loads(args.suite_json.read_text(encoding="utf-8")))
    if args.write is None:
        print(block)
    else:
        args.write.write_text(replace_markdown_block(args.write.read_text(encoding="utf-8"), block), encoding="utf-8")
        print(f"-> {args.write}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
