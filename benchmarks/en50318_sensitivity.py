"""EN 50318 one-at-a-time sensitivity study (prints the table of docs/validation.md).

Usage: ``python benchmarks/en50318_sensitivity.py [--speed 250] [--json out.json] [--figure out.png]``

Runs :func:`pantodyn.studies.sensitivity.en50318_sensitivity` with its default cases: one
full FE run per model case (29 runs with the baseline, 1-8 s each depending on the machine) plus
post-processing cases on the baseline records. The preset is not modified. The markdown table
goes to stdout, a summary of which cases move which indicator across its range to stderr.
"""

from __future__ import annotations

import argparse
import sys


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speed", type=float, default=250.0, help="train speed [km/h]")
    ap.add_argument("--json", help="also write the result as JSON here")
    ap.add_argument("--figure", help="also write the bar chart (PNG) here")
    args = ap.parse_args()

    from pantodyn.studies.sensitivity import en50318_sensitivity

    def progress(done, total, label):
        print(f"[{done}/{total}] {label}", file=sys.stderr, flush=True)

    result = en50318_sensitivity(speed_kmh=args.speed, progress=progress)
    print(result.to_markdown())
    print(result.summary(), file=sys.stderr)
    if args.json:
        from pantodyn.io import write_json

        write_json(result.to_dict(), args.json)
    if args.figure:
        from pantodyn.io import write_figure

        write_figure(result.plot(), args.figure)


if __name__ == "__main__":
    main()
