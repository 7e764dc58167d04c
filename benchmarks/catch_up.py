"""Catch-up benchmark: a show's late joiner reaching the show's present.

    python benchmarks/catch_up.py [--quick]

pet.act with the benchmark show's scene (tests/showkit.py) and five live commands
(at 7-11 s), joined 15 s, 60 s and 600 s into the show (--quick: not 600 s), at 30 and
100 Hz: a fresh runtime with the log applied, then `Runtime.catch_up` to the frame due.
Baseline, in the same run on the same runtime: stepping it there frame by frame with
the foresight off (what catch_up did before it started the filter afresh). Each figure
is the min / median of 3 runs, beside its goal: <= 20 ms on a quiet machine whatever the
show's length (a share of a rejoin's 1 s), and the ratio to the baseline.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

from animotion.compiler import build, compile_source  # noqa: E402
from animotion.runtime.engine import Runtime  # noqa: E402
from animotion.show import log  # noqa: E402

from showkit import SHOW_ACT  # noqa: E402

LIVE = [{"look": [0.2, 0.7]}, {"select": "SAD", "level": 0.6}, {"look": [0.8, 0.3]}, {"release": "SAD"},
        {"look": [0.5, 0.5]}]
GOAL = 0.020  # seconds


def stepped(rt: Runtime, frame: int) -> None:
    """The baseline: every frame stepped, its output discarded, no plans foreseen."""
    rt._foresight = False
    while rt.frame < frame:
        rt.step()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="joins at 15 s and 60 s only")
    args = ap.parse_args()
    pet = build("pet.act").plan
    band = compile_source(SHOW_ACT, str(ROOT / "library" / "band.act")).plan
    entries = [(t, log.to_json(c)) for t, c in log.scene_commands(band, "band")]
    entries += [(7.0 + i, json.dumps(c)) for i, c in enumerate(LIVE)]
    print(f"catch-up of a late joiner (pet.act, the show's scene + {len(LIVE)} live commands); "
          f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at the start")
    for rate in (30.0, 100.0):
        for at in (15.0, 60.0) if args.quick else (15.0, 60.0, 600.0):
            frame = int(at * rate)
            times: dict[str, list[float]] = {"catch_up": [], "stepped": []}
            for _ in range(3):
                for name, how in (("catch_up", Runtime.catch_up), ("stepped", stepped)):  # taking turns
                    rt = Runtime(pet, rate=rate, seed=0)
                    log.apply(rt, entries, print)
                    t0 = time.perf_counter()
                    how(rt, frame)
                    times[name].append(time.perf_counter() - t0)
            new, old = (np.array(times[k]) for k in ("catch_up", "stepped"))
            print(f"{rate:5g} Hz, {at:5g} s of show: catch_up min {new.min() * 1e3:7.2f} median {np.median(new) * 1e3:7.2f} ms"
                  f" (goal <= {GOAL * 1e3:.0f} ms);  stepping min {old.min() * 1e3:8.1f} median {np.median(old) * 1e3:8.1f} ms;"
                  f"  ratio of minima {new.min() / old.min():.3f}")
    print(f"load average {os.getloadavg()[0]:.1f} at the end")
    return 0


if __name__ == "__main__":
    sys.exit(main())
