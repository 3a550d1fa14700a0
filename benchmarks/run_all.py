"""Every benchmark in turn (`make bench`): simulator, vision, planner, flight log, CRTP link,
and the paper campaign on 1 and 2 workers. Each prints its figures beside a reference measured
in the same run."""

from __future__ import annotations

import runpy
import sys
from pathlib import Path

SCRIPTS = ["bench_sim.py", "bench_vision.py", "bench_planning.py", "bench_flight_log.py",
           "bench_crtp.py", "bench_campaign.py"]


def main() -> None:
    here = Path(__file__).parent
    for name in SCRIPTS:
        print(f"\n=== {name}", flush=True)
        sys.argv = [name]
        runpy.run_path(str(here / name), run_name="__main__")


if __name__ == "__main__":
    main()
