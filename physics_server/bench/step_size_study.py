#!/usr/bin/env python3
"""Step-size study: runs the shipped gait scenarios (and two terrain cases) in-process at several physics steps (and
solver iterations) and prints, per scenario and variant, what a larger step changes against
the reference (the first variant): distance, duty factor measured from foot contact
(summary duty_factor, from foot contact, mean over the legs), body tilt, heading, whether the scenario's
expectations held, and the physics cost in ms of wall per simulated second.

  physics_server/bench/step_size_study.py [--bin-dir build/bin] [--variants 1:10,2:10,5:10]
                                           [--scenarios default,flat_ripple,...] [--out DIR]

A variant is step_ms:solver_iterations. Prints a Markdown table (the one in
physics_server/README.md).
"""
import argparse
import json
import pathlib
import statistics
import subprocess
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCENARIOS = ["default", "flat_ripple", "flat_slow_wave", "gait_transitions", "turn_left",
             "turn_right", "backward", "stand", "box", "gap", "slope", "rocks"]
# Terrain cases of the study (the tripod walking into figure 17's kinds of features), beside
# the shipped scenarios.
STUDY_SCENARIOS = {
    "box": """name: box
duration_s: 20
gait: tripod
terrain: [{type: box, x: 0.6, y: 0.0, length: 0.05, width: 0.40, height: 0.03}]
""",
    "gap": """name: gap
duration_s: 20
gait: tripod
terrain: [{type: gap, x: 0.6, width: 0.05}]
""",
    "slope": """name: slope
duration_s: 20
gait: tripod
terrain: [{type: slope, x: 0.3, length: 0.6, angle_deg: 10}]
""",
    "rocks": """name: rocks
duration_s: 20
gait: tripod
terrain:
  - {type: rocks, x: 0.3, y: 0.0, length: 2.0, width: 1.0, density: 20, max_height: 0.02}
""",
}


def run(bin_dir, scenario, step_ms, iterations, work):
    name = f"{scenario}-{step_ms}-{iterations}"
    text = STUDY_SCENARIOS.get(scenario) or (ROOT / "scenarios" / f"{scenario}.yaml").read_text()
    if "\nphysics:" in "\n" + text:
        sys.exit(f"{scenario}.yaml has a physics section: the study cannot override it")
    path = work / f"{name}.yaml"
    path.write_text(text + f"\nphysics: {{step_ms: {step_ms}, solver_iterations: {iterations}}}\n")
    out = work / name
    subprocess.run([str(bin_dir / "hannibal"), "launch", str(path), "--in-process", "--no-progress",
                    "--no-plots", "--out", str(out)], stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL, check=False)
    d = json.loads((out / "summary.json").read_text())
    contact = [v for v in (d.get("duty_factor") or {}).values() if v is not None]
    return {
        "distance": d["distance_m"],
        "contact": statistics.mean(contact) if contact else None,
        "tilt": max(d["max_abs_roll_deg"], d["max_abs_pitch_deg"]),
        "heading": d["heading_change_deg"],
        "passed": d["passed"],
        "ms_per_s": 1e3 * d["in_process"]["physics_s"] / d["sim_time_s"],
    }


def rel(value, ref, floor):
    """Relative difference in %, or '–' when the reference is too small to divide by."""
    if value is None or ref is None or abs(ref) < floor:
        return "–"
    return f"{100.0 * (value - ref) / abs(ref):+.2f} %"


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--bin-dir", default=str(ROOT / "build" / "bin"))
    p.add_argument("--variants", default="1:10,2:10,5:10")
    p.add_argument("--scenarios", default=",".join(SCENARIOS))
    p.add_argument("--out", help="keep the run directories here (default: a temporary one)")
    a = p.parse_args()
    variants = [tuple(v.split(":")) for v in a.variants.split(",")]
    bin_dir = pathlib.Path(a.bin_dir)
    with tempfile.TemporaryDirectory() as tmp:
        work = pathlib.Path(a.out or tmp)
        work.mkdir(parents=True, exist_ok=True)
        print("| scenario | step ms : iterations | distance m | Δ distance | duty (contact) | Δ duty "
              "| max tilt ° | heading ° | Δ heading | passed | physics ms / sim s |")
        print("|---|---|---|---|---|---|---|---|---|---|---|")
        for scenario in a.scenarios.split(","):
            ref = None
            for step_ms, iterations in variants:
                r = run(bin_dir, scenario, step_ms, iterations, work)
                ref = ref or r
                contact = "–" if r["contact"] is None else f"{r['contact']:.4f}"
                print(f"| {scenario} | {step_ms} : {iterations} | {r['distance']:.3f} "
                      f"| {rel(r['distance'], ref['distance'], 0.05)} | {contact} "
                      f"| {rel(r['contact'], ref['contact'], 0.01)} | {r['tilt']:.2f} "
                      f"| {r['heading']:.1f} | {rel(r['heading'], ref['heading'], 10.0)} "
                      f"| {'yes' if r['passed'] else 'NO'} | {r['ms_per_s']:.1f} |", flush=True)


if __name__ == "__main__":
    main()
