#!/usr/bin/env python3
"""Re-decides the contact check from the step table a `tmsr_sim` run wrote, under the rule of
`src/study/tmsr_sim/contact_check.rs` (`settles`), without rerunning anything.

    python3 tools/recheck_contact_steps.py output/tmsr_sim [--peaks-only]

Reads `contact_sweep_integrator_steps.csv` (every disagreement under every step; needs
`confirm_dt_fractions`) and prints how many disagreements the finer step has converged on,
of those how many are the reference's errors and how many the study step's (by damping), and
where it has not converged (by stiffness and damping). Two runs end alike when both survive
with peak foot forces within 2 %, or both fail by the same kind of rule at failure times within
2 % of the later one (or one step of the larger). `--peaks-only` applies the rule before the
fifteenth session (peaks within 2 % for failed runs too), to compare. Standard library only.
"""

import argparse
import csv
import os
from collections import Counter, defaultdict

SETTLED = 0.02


def kind(failure):
    """A failure's text without its foot and numbers ("toe edge", "foot normal force ...")."""
    words = failure.split()
    if "edge" in words and words.index("edge") > 0:
        return words[words.index("edge") - 1] + " edge"
    return " ".join(w for w in words if not any(c.isdigit() for c in w))


def settles(a, b, peaks_only):
    if a["outcome"] != b["outcome"]:
        return False
    pa, pb = float(a["peak_foot_force_N"]), float(b["peak_foot_force_N"])
    if a["outcome"] == "success" or peaks_only:
        return abs(pa - pb) <= SETTLED * max(abs(pa), abs(pb))
    ta, tb = float(a["failure_time_s"]), float(b["failure_time_s"])
    dt = max(float(a["dt_s"]), float(b["dt_s"]))
    return kind(a["failure"]) == kind(b["failure"]) and abs(ta - tb) <= max(SETTLED * max(ta, tb), dt)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("dir", help="a tmsr_sim output folder")
    ap.add_argument("--peaks-only", action="store_true")
    args = ap.parse_args()
    runs = defaultdict(lambda: defaultdict(list))
    with open(os.path.join(args.dir, "contact_sweep_integrator_steps.csv")) as f:
        for r in csv.DictReader(f):
            key = tuple(r[k] for k in ("sole_scale", "stiffness_scale", "damping_scale",
                                       "friction", "experiment"))
            runs[key][r["step"]].append(r)
    count, moving = Counter(), Counter()
    for key, steps in sorted(runs.items()):
        study, finer = steps["study"][0], steps["finer"]
        finest = steps["finer, smaller step"]
        if not finer or not finest:
            count["not tested"] += 1
            continue
        # The reference integrator's two smallest steps, larger first.
        before = finest[-2] if len(finest) > 1 else finer[0]
        if not settles(before, finest[-1], args.peaks_only):
            moving[f"stiffness x{key[1]}, damping x{key[2]}"] += 1
            continue
        if finer[0]["outcome"] == study["outcome"]:
            count["the reference's errors"] += 1
        else:
            count[f"the study step's errors at damping x{key[2]}"] += 1
    decided = sum(v for k, v in count.items() if k != "not tested")
    print(f"{len(runs)} disagreements; the finer step has converged on {decided}:")
    for k, v in sorted(count.items()):
        print(f"  {k}: {v}")
    print(f"not converged on {sum(moving.values())}:")
    for k, v in sorted(moving.items()):
        print(f"  {k}: {v}")


if __name__ == "__main__":
    main()
