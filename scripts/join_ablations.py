"""Join measured ablations of the same ablation and cap, trained over different seeds, into one table.

Each part is a committed stem (``chapters/ablations/<name>``) or a results folder
(``results/ablations/<name>-<scale>/``). An agent is taken from the first part that holds it; an agent that two
parts hold must be the same in both (an agent computes alone, whatever its batch), else the join is refused.
Every row's claims and paper table are computed again from the joined agents
(:func:`hrl_teach.experiments.ablations.join_ablations`). For example, four rooms' ``fairis`` row at 5 seeds from
the 3-seed table and a run of seeds 3 and 4 alone::

    hrl-teach ablation exp1-four-rooms --mazes four_rooms --seeds 3 4 --step-cap 250000 --rows fairis
    python scripts/join_ablations.py --seeds 0 1 2 3 4 --rows fairis --out /tmp/fairis5 \\
        chapters/ablations/exp1-four-rooms-amd results/ablations/exp1-four-rooms-paper-custom
"""

from __future__ import annotations

import argparse
import sys

from hrl_teach.errors import UserError
from hrl_teach.experiments.ablations import join_ablations


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("parts", nargs="+", help="stems or results folders, the first preferred")
    parser.add_argument("--seeds", type=int, nargs="+", required=True, help="the seeds of the joined table")
    parser.add_argument("--rows", nargs="+", help="only these rows (default: every row of any part)")
    parser.add_argument("--out", required=True, help="the joined table's stem (.csv, .md, .json, -tables, -agents)")
    args = parser.parse_args(argv)
    try:
        joined = join_ablations(args.parts, args.out, args.seeds, args.rows)
    except UserError as exc:
        print(f"join_ablations: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # --out where nothing can be written
        print(
            f"join_ablations: error: cannot write {exc.filename!r} ({exc.strerror}); choose another --out",
            file=sys.stderr,
        )
        return 2
    print(joined.provenance())
    print(joined.summary().to_string())
    print(f"written: {args.out}.csv, .md, .json, -tables.csv, -agents.csv")
    return 0


if __name__ == "__main__":
    sys.exit(main())
