"""The one-robot contact bench (SPEC 11.2): one row per case, law and wheel-servo gain.

    python benchmarks/bench_contact_law.py [--laws twist,centre,at_b,heading]
        [--servos 50:500,50:0,500:0] [--cases translate,spin] [--duration 20]
        [--places rolling,shared] [--leans 0,10] [--bounds 0,0.0005]
        [--scenario paper_bspline_3_differential]

The cases are SPEC 11.2's (:func:`~drake_push.sim.contact_bench.spec_cases`) and two
sweeps of the translation's direction (:func:`~drake_push.sim.contact_bench.sweep_cases`).
Each row is one :func:`drake_push.sim.contact_bench.run_bench` run (one differential
robot against the prescribed object, the loop's plant, wheels and law): the steady place
error ``|s - s_d|`` and its drift over the last 4 s, the peak after the start, the normal
force's worst relative error and minimum, the RMS slip and heading error, and the median
relative errors of the measured forward speed and turn rate against the commanded ones.
``pass`` marks SPEC 11.2's marks (steady < 2 mm, drift < 0.1 mm/s, peak < 5 mm, f_n within
30 % of f_d and never zero). ``holdable`` says whether any law that sets only the wheels'
speeds can meet them (:func:`~drake_push.sim.contact_bench.case_demands`): the heading's
largest angle from the normal within ``atan(0.3 / mu)`` (the force mark: SPEC 11.2's 30 %
against the friction's indeterminacy, :func:`~drake_push.sim.contact_bench.force_band`) and
the outer wheel's largest rim speed within its top speed (both columns before it).
``--servos`` lists ``k_d:k_t`` pairs: ``plant.robot_damping``
(the wheel motors' velocity-servo gain k_d; the law's K_VR = 1 / k_d follows) and
``plant.wheel_turn_damping`` (the same for turning; 0 = k_d). ``--places`` lists law
twist's ``controller.differential_places`` to run, ``--leans`` its
``controller.differential_lean`` rates (0: off) and ``--bounds`` its
``controller.rolling_bound`` [m] (0: unbounded); the last two default to the scenario's
(the shipped law), and the other laws ignore all three; for
"rolling" the place error is also given against the law's own, rolled place (``own
steady``, ``own peak``) with how far that place rolled from the plan's (``rolled``).
"""

from __future__ import annotations

import argparse
import time

from drake_push.scenario import load_scenario, replace
from drake_push.sim.contact_bench import (
    case_demands,
    figures,
    run_bench,
    spec_cases,
    sweep_cases,
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--laws", default="twist,centre,at_b,heading")
    parser.add_argument("--servos", default="50:500,50:0,500:0", help="k_d:k_t pairs [N s/m]")
    parser.add_argument("--cases", default="", help="comma-separated name filters")
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--places", default="rolling,shared", help="law twist's places")
    parser.add_argument(
        "--leans", default="", help="law twist's controller.differential_lean rates [1/s]"
    )
    parser.add_argument("--bounds", default="", help="law twist's controller.rolling_bound [m]")
    parser.add_argument("--scenario", default="paper_bspline_3_differential")
    args = parser.parse_args()
    base = load_scenario(args.scenario)
    leans = args.leans.split(",") if args.leans else [f"{base.controller.differential_lean:g}"]
    bounds = args.bounds.split(",") if args.bounds else [f"{base.controller.rolling_bound:g}"]
    filters = [f for f in args.cases.split(",") if f]
    cases = [
        c
        for c in spec_cases(args.duration) + sweep_cases(args.duration)
        if not filters or any(f in c.name for f in filters)
    ]
    print(
        "| case | law | k_d:k_t [N s/m] | steady [mm] | drift [mm/s] | peak [mm] | f_n error | "
        "min f_n [N] | slip [mm/s] | heading [deg] | v error | omega error | pass | "
        "own steady [mm] | own peak [mm] | rolled [mm] | heading's max angle [deg] | "
        "rim speed / top | holdable | wall [s] |"
    )
    print("|" + "---|" * 20)
    for case in cases:
        for servo in args.servos.split(","):
            damping, turn = (float(x) for x in servo.split(":"))
            scenario = replace(base, plant={"robot_damping": damping, "wheel_turn_damping": turn})
            runs = [
                (law, places, lean, bound)
                for law in args.laws.split(",")
                for places in (args.places.split(",") if law == "twist" else ["shared"])
                for lean in (leans if law == "twist" else ["0"])
                for bound in (bounds if law == "twist" and places == "rolling" else ["0"])
            ]
            for law, places, lean, bound in runs:
                start = time.perf_counter()
                run = replace(
                    scenario,
                    controller={
                        "differential_places": places,
                        "differential_lean": float(lean),
                        "rolling_bound": float(bound),
                    },
                )
                log = run_bench(run, case, law=law)
                need = case_demands(run, case)
                f, own = figures(log), figures(log, against="own")
                wall = time.perf_counter() - start
                name = law
                if law == "twist":
                    lean_text = f", lean {lean}" if float(lean) > 0 else ""
                    bound_text = f", bound {float(bound) * 1e3:g} mm" if float(bound) > 0 else ""
                    name = f"twist ({places}{lean_text}{bound_text})"
                print(
                    f"| {case.name} | {name} | {servo} | {f.steady * 1e3:.2f} | "
                    f"{f.drift * 1e3:.3f} | {f.peak * 1e3:.2f} | {f.force_error:.2f} | "
                    f"{f.min_force:.2f} | {f.slip * 1e3:.2f} | {f.heading * 57.2958:.1f} | "
                    f"{f.v_error:.2f} | {f.omega_error:.2f} | {'yes' if f.passes() else 'no'} | "
                    f"{own.steady * 1e3:.2f} | {own.peak * 1e3:.2f} | "
                    f"{abs(log.reference).max() * 1e3:.2f} | "
                    f"{need.max_heading_angle * 57.2958:.1f} | "
                    f"{need.max_rim_speed / need.top_speed:.2f} | "
                    f"{'yes' if need.holdable else 'no'} | {wall:.1f} |",
                    flush=True,
                )


if __name__ == "__main__":
    main()
