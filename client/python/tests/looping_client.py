"""A Python client for the concurrency test: plays case N (its 201 samples,
over and over) through the daemon until its stdin is closed, then writes
every answer as `sgp solve` CSV rows. Prints `running` once it has been
served a first full pass, so that the test knows it is in the loop.

usage: python looping_client.py SERVICE WAIT CASE OUT.csv
"""

from __future__ import annotations

import select
import sys

import sgp
from sgp.csvio import SOLUTION_HEADER_LINE, format_solution_row
from sgp.trajectory import Case


def main() -> int:
    service, wait, case, out_path = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
    samples = Case(case).samples()
    rows = []
    passes = 0
    with sgp.Client(service, wait) as c:
        while True:
            for s in samples:
                sol = c.solve(s.t, s.x, s.xd, s.xdd, timeout=5.0)
                rows.append(format_solution_row(sol.t, sol.status, sol.tau, sol.lambda_))
            passes += 1
            if passes == 1:
                print("running", flush=True)
            if select.select([sys.stdin], [], [], 0)[0] and not sys.stdin.read():
                break  # stdin closed: the test says stop
    with open(out_path, "w", newline="") as f:
        f.write(SOLUTION_HEADER_LINE + "".join(rows))
    print(f"passes {passes}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
