#!/usr/bin/env python3
"""The second reading of the paper's Fig. 1 (docs/twin.md, "What cannot be matched"): the
accumulator stays on the recuperation cylinder during the lift, a gas spring that carries part
of the load, instead of discharging into the piston line through the damper.

A first-order (quasi-static) estimate on the twin's own series without the accumulator: the
spring's torque P_A A_p r takes the place of line pressure P_A A_p / A_c, so each stop spike
rides on a baseline lower by P_A(top) A_p / A_c and keeps its cycle-to-cycle spread (the
operator's ramps); the spring's work over a lift, the integral of P_A dV over the recuperation
cylinder's swept volume (polytropic gas, eq. 1's gas law), is the share of the lift's work it
carries. The twin does not run this circuit; this is the estimate a reader can check by hand.

Usage: hydrobench-sim --accumulator off --seed 1 --out off.mcap
       hydrobench analyse off.mcap --json > off.json
       python3 docs/scripts/gas_spring_scan.py off.json
"""
import json
import math
import statistics
import sys

# data/params/lv184a10.toml and data/scenarios/bench-series.toml
L, B1, GAMMA = 1.0, 0.7, 1.3963          # m, m, rad (eq. 3 geometry)
PHI_TOP, PHI_BOTTOM = 0.6, 0.05          # rad
D_C, V0, P0, K = 0.12, 0.010, 8.0e6, 1.41  # m, m^3, Pa, polytropic exponent


def stroke() -> float:
    """The cylinders' rod travel over a lowering [m] (eq. 3: s(phi) by the cosine rule)."""
    s = lambda phi: math.sqrt(L * L + B1 * B1 - 2 * L * B1 * math.cos(GAMMA + phi))
    return s(PHI_TOP) - s(PHI_BOTTOM)


def spring(p_top: float, d_p: float):
    """(swept volume [m^3], P_A at the bottom [Pa], work over a lift [J]) of a gas spring at
    p_top when the boom is up."""
    area_p = math.pi / 4 * d_p * d_p
    swept = area_p * stroke()
    v_top = V0 * (P0 / p_top) ** (1 / K)           # gas volume at the top
    v_bottom = v_top - swept
    p_bottom = p_top * (v_top / v_bottom) ** K
    # work of a polytrope from v_bottom to v_top: (p1 V1 - p2 V2) / (K - 1)
    work = (p_bottom * v_bottom - p_top * v_top) / (K - 1)
    return swept, p_bottom, work


def main() -> None:
    run = json.load(open(sys.argv[1]))["runs"][0]
    peaks = [c["peak_piston_mpa"] for c in run["cycles"]]
    lift_kj = statistics.mean(c["cylinder_energy_kj"] for c in run["cycles"])
    mean0, sd0 = statistics.mean(peaks), statistics.stdev(peaks)
    area_c = math.pi / 4 * D_C * D_C
    print(f"without the accumulator: peak {mean0:.2f} MPa, SD {sd0:.2f}, lift work {lift_kj:.1f} kJ")
    print("| P_A at the top [MPa] | d_p [mm] | swept [L] | P_A at the bottom [MPa] "
          "| mean peak [MPa] | SD [MPa] | peak ratio | share |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|")
    for p_top_mpa in (10.0, 12.0, 14.0):
        for d_p_mm in (65.0, 80.0, 91.0):
            swept, p_bottom, work = spring(p_top_mpa * 1e6, d_p_mm / 1e3)
            drop = p_top_mpa * (math.pi / 4 * (d_p_mm / 1e3) ** 2) / area_c
            peak = mean0 - drop
            share = work / 1e3 / lift_kj
            print(f"| {p_top_mpa:.0f} | {d_p_mm:.0f} | {swept * 1e3:.2f} | {p_bottom / 1e6:.1f} "
                  f"| {peak:.2f} | {sd0:.2f} | {mean0 / peak:.2f} | {share:.0%} |")


if __name__ == "__main__":
    main()
