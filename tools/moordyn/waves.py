#!/usr/bin/env python3
"""fhsim against MoorDyn 2.7.2 in waves: the WD0050 chain with its fairlead held still.

The line is MoorDyn's own test case tests/Mooring/WD0050_Chain.txt (410 m of chain,
d = 0.252 m, 390 kg/m, EA = 1.674e9 N, damping ratio 1, Cd 1.37, Ca 1, CdAx 0.64, CaAx 0,
from an anchor at (400, 0) on the seabed in 50 m of water to a fairlead at the surface;
seabed 1e5 Pa/m and 1e4 Pa s/m, friction coefficient 0.5), here in 410 segments of 1 m, in

  regular: H = 6 m, T = 10 s, travelling along the line (toward +x, from the fairlead to
           the anchor): fixtures/sea/wd0050_regular.xml;
  jonswap: Hs 4 m, Tp 10 s, gamma 3.3, the components listed in
           fixtures/sea/wd0050_jonswap.csv (made by --make-components, kept in the
           repository so both programs read the same sea): fixtures/sea/wd0050_jonswap.xml.

MoorDyn gets the same components through `WaveKin 7` and `wave_frequencies.txt` (one line
`omega re im beta` per component, after a first line at omega = 0; c = i a e^{i phi} is the
complex amplitude of a cos(omega t - k (x cos beta + y sin beta) + phi), MoorDyn's
SpectrumKin.cpp taking eta = Im sum c e^{i(omega t - k x)}); MoorDyn has no ramp and no
Doppler shift, and neither run here has them. MoorDyn solves its static initial condition
without waves, and fhsim starts from MoorDyn's nodes (its solver stops short of the discrete
equilibrium, 0.29 % in fairlead tension at threshIC 1e-5, and the relaxation would count as
a difference); both start the waves at t = 0.

For each case: the fairlead tension |T + Td| of the top segment (MoorDyn's GetLineFairTen,
fhsim's |Line.ForceB|) every 0.1 s, the RMS of their difference relative to the RMS of
MoorDyn's fluctuation about its mean, the means, and the wall time of each integration,
back to back (fhsim's `wall_s` from --stats; MoorDyn's stepping loop, one Step() per 0.1 s,
the fairlead held still, MoorDyn sub-stepping at its dtM).

Usage (from the repository root, after `cargo build --release`):
    python3 tools/moordyn/waves.py [--cases regular,jonswap] [--duration S] [--cfl 0.1]
                                   [--reference]  # rewrite fixtures/sea/moordyn/*.csv
    python3 tools/moordyn/waves.py --make-components  # rewrite fixtures/sea/wd0050_jonswap.csv

Requires `pip install moordyn==2.7.2`.
"""

import argparse
import cmath
import json
import math
import os
import random
import re
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
FHSIM = os.path.join(ROOT, "target", "release", "fhsim")
SEA = os.path.join(ROOT, "fixtures", "sea")
REFERENCE = os.path.join(SEA, "moordyn")

# WD0050 (MoorDyn tests/Mooring/WD0050_Chain.txt), 410 segments.
LINE = dict(diam=0.252, mass=390.0, ea=1.674e9, ba=-1.0, cd=1.37, ca=1.0, cdax=0.64, caax=0.0,
            length=410.0, segments=410, anchor_x=400.0, depth=50.0, kbot=1.0e5, cbot=1.0e4,
            mu=0.5, rho=1025.0, g=9.80665)

REGULAR = dict(height=6.0, period=10.0, direction_deg=0.0, phase=0.0)
# Simulated seconds: MoorDyn sums the 30 components at every node at every RK2 stage, about
# 11 s of wall time per simulated second here, so the JONSWAP run is the shorter.
DURATION = dict(regular=60.0, jonswap=40.0)
JONSWAP = dict(hs=4.0, tp=10.0, gamma=3.3, components=30, band=(0.3, 2.0), seed=7, direction_deg=0.0)


def jonswap_density(w, hs, tp, gamma):
    """DNV-RP-C205 (2010) eq. 3.5.5: the JONSWAP spectrum, m^2 s/rad."""
    wp = 2 * math.pi / tp
    sigma = 0.07 if w <= wp else 0.09
    a_gamma = 1 - 0.287 * math.log(gamma)
    pm = 5.0 / 16.0 * hs * hs * wp ** 4 * w ** -5 * math.exp(-1.25 * (w / wp) ** -4)
    return a_gamma * pm * gamma ** math.exp(-0.5 * ((w - wp) / (sigma * wp)) ** 2)


def make_components():
    """Equal bins over the band; each component's variance the bin's integral (Simpson, 64
    panels), its frequency at a random place in the bin, its phase random (Python's
    Mersenne Twister with the seed: the file, not the generator, is what both programs
    read)."""
    j = JONSWAP
    rng = random.Random(j["seed"])
    lo, hi = j["band"]
    n = j["components"]
    width = (hi - lo) / n
    rows = []
    for i in range(n):
        a = lo + i * width
        m = 64
        h = width / m
        s = sum((1 if k in (0, m) else 4 if k % 2 else 2) * jonswap_density(a + k * h, j["hs"], j["tp"], j["gamma"])
                for k in range(m + 1)) * h / 3
        omega = a + rng.random() * width
        phase = 2 * math.pi * rng.random()
        rows.append((omega, math.sqrt(2 * s), phase, j["direction_deg"]))
    path = os.path.join(SEA, "wd0050_jonswap.csv")
    with open(path, "w") as fh:
        fh.write("# The JONSWAP sea of fixtures/sea/wd0050_jonswap.xml (Hs %g m, Tp %g s, gamma %g): %d\n"
                 % (j["hs"], j["tp"], j["gamma"], n))
        fh.write("# components over %g-%g rad/s, made by tools/moordyn/waves.py --make-components\n" % j["band"])
        fh.write("omega_rad_s, amplitude_m, phase_rad, direction_deg\n")
        for r in rows:
            fh.write("%.17g, %.17g, %.17g, %.17g\n" % r)
    m0 = sum(a * a / 2 for _, a, _, _ in rows)
    print("wrote %s: %d components, 4 sqrt(m0) = %.4f m" % (path, n, 4 * math.sqrt(m0)))


def components(case):
    """(omega, amplitude, phase, direction_rad) of the case's sea."""
    if case == "regular":
        r = REGULAR
        return [(2 * math.pi / r["period"], r["height"] / 2, r["phase"], math.radians(r["direction_deg"]))]
    out = []
    with open(os.path.join(SEA, "wd0050_jonswap.csv")) as fh:
        for line in fh:
            if line.startswith("#") or line.startswith("omega"):
                continue
            w, a, p, d = (float(x) for x in line.split(","))
            out.append((w, a, p, math.radians(d)))
    return out


def moordyn_input(cfl):
    L = LINE
    opts = [
        ("0", "writeLog"), ("%.10g" % L["g"], "g"), ("%.10g" % L["rho"], "WtrDnsty"),
        ("%.10g" % L["depth"], "WtrDpth"), ("%.10g" % L["kbot"], "kBot"), ("%.10g" % L["cbot"], "cBot"),
        ("%.10g" % L["mu"], "FrictionCoefficient"), ("0", "ICgenDynamic"), ("%.10g" % cfl, "CFL"),
        ("1e-5", "threshIC"), ("300", "TmaxIC"), ("7", "WaveKin"), ("1", "disableOutput"),
        ("1", "disableOutTime"),
    ]
    lines = [
        "--------------------- MoorDyn Input File ------------------------------------",
        "WD0050 chain in waves, written by tools/moordyn/waves.py",
        "----------------------- LINE TYPES ------------------------------------------",
        "TypeName   Diam    Mass/m     EA         BA/-zeta    EI         Cd     Ca     CdAx    CaAx",
        "(name)     (m)     (kg/m)     (N)        (N-s/-)     (N-m^2)    (-)    (-)    (-)     (-)",
        "chain  %.10g  %.10g  %.10g  %.10g  0  %.10g  %.10g  %.10g  %.10g"
        % (L["diam"], L["mass"], L["ea"], L["ba"], L["cd"], L["ca"], L["cdax"], L["caax"]),
        "---------------------- POINT PROPERTIES --------------------------------",
        "ID    Type      X       Y       Z       Mass   Volume  CdA    Ca",
        "(#)   (-)       (m)     (m)     (m)     (kg)   (m^3)   (m^2)  (-)",
        "1     Fixed    %.10g  0.0  %.10g  0  0  0  0" % (L["anchor_x"], -L["depth"]),
        "2     Coupled  0.0  0.0  0.0  0  0  0  0",
        "---------------------- LINES ----------------------------------------",
        "ID   LineType   AttachA  AttachB  UnstrLen  NumSegs  LineOutputs",
        "(#)   (name)     (#)      (#)       (m)       (-)     (-)",
        "1     chain      1        2        %.10g   %d   -" % (L["length"], L["segments"]),
        "---------------------- OPTIONS -----------------------------------------",
    ]
    lines += ["%-16s %s" % o for o in opts]
    lines.append("------------------------- need this line --------------------------------------")
    return "\n".join(lines) + "\n"


def wave_frequencies(comps):
    """MoorDyn's wave_frequencies.txt: a first line at omega = 0, then c = i a e^{i phi}."""
    rows = ["0.0 0.0 0.0 0.0"]
    for w, a, p, d in comps:
        c = 1j * a * cmath.exp(1j * p)
        rows.append("%.17g %.17g %.17g %.17g" % (w, c.real, c.imag, d))
    return "\n".join(rows) + "\n"


def run_moordyn(comps, duration, cfl, out_dt=0.1):
    import moordyn
    wd = tempfile.mkdtemp(prefix="moordyn_waves_")
    infile = os.path.join(wd, "line.txt")
    with open(infile, "w") as fh:
        fh.write(moordyn_input(cfl))
    with open(os.path.join(wd, "wave_frequencies.txt"), "w") as fh:
        fh.write(wave_frequencies(comps))
    system = moordyn.Create(infile)
    moordyn.SetVerbosity(system, moordyn.LEVEL_ERR)
    x0, v0 = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
    if moordyn.Init(system, x0, v0):
        raise RuntimeError("MoorDyn Init failed")
    line = moordyn.GetLine(system, 1)
    # The interior nodes MoorDyn's static solve left (MoorDyn's frame), for fhsim to start from.
    nodes = [list(moordyn.GetLineNodePos(line, i)) for i in range(1, LINE["segments"])]
    rows = [(0.0, moordyn.GetLineFairTen(line))]
    n = int(round(duration / out_dt))
    wall = time.perf_counter()
    for i in range(1, n + 1):
        moordyn.Step(system, x0, v0, (i - 1) * out_dt, out_dt)
        rows.append((i * out_dt, moordyn.GetLineFairTen(line)))
    wall = time.perf_counter() - wall
    moordyn.Close(system)
    return rows, wall, nodes


def initial_condition(nodes):
    """An <INITIALIZATION> with the line's nodes at MoorDyn's (fhsim's frame: z down), at rest."""
    values = ",".join("%.17g,%.17g,%.17g,0,0,0" % (x, y, -z) for x, y, z in nodes)
    return '  <INITIALIZATION>\n    <InitialCondition Line.Nodes="%s"/>\n  </INITIALIZATION>\n' % values


def run_fhsim(case, duration, nodes):
    wd = tempfile.mkdtemp(prefix="fhsim_waves_")
    model = os.path.join(SEA, "wd0050_%s.xml" % case)
    with open(model) as fh:
        text = fh.read()
    text = re.sub(r'TEnd="[^"]*"', 'TEnd="%g"' % duration, text)
    text = re.sub(r'TOutput="0:0.1:[^"]*"', 'TOutput="0:0.1:%g"' % duration, text)
    # Both start from MoorDyn's static shape: its stationary solver stops short of the
    # discrete equilibrium (its fairlead tension 0.29 % above fhsim's converged one), and the
    # relaxation that follows would otherwise count as a difference.
    text = text.replace("  <SIMULATION>", initial_condition(nodes) + "  <SIMULATION>", 1)
    path = os.path.join(SEA, ".waves_%s_run.xml" % case)
    with open(path, "w") as fh:
        fh.write(text)
    stats = os.path.join(wd, "stats.json")
    try:
        subprocess.run([FHSIM, "run", path, "-o", wd, "--stats", stats, "--quiet"], check=True)
    finally:
        os.remove(path)
    with open(stats) as fh:
        st = json.load(fh)
    rows = []
    with open(os.path.join(wd, "wd0050_%s.csv" % case)) as fh:
        next(fh)
        for line in fh:
            v = [float(x) for x in line.split(",")]
            rows.append((v[0], math.sqrt(v[1] ** 2 + v[2] ** 2 + v[3] ** 2)))
    return rows, st


def metrics(md, fh):
    assert len(md) == len(fh), (len(md), len(fh))
    a = [r[1] for r in md]
    b = [r[1] for r in fh]
    mean = sum(a) / len(a)
    fluct = math.sqrt(sum((x - mean) ** 2 for x in a) / len(a))
    rms = math.sqrt(sum((x - y) ** 2 for x, y in zip(a, b)) / len(a))
    return dict(moordyn_mean=mean, fhsim_mean=sum(b) / len(b), moordyn_fluctuation_rms=fluct,
                rms_difference=rms, rms_over_fluctuation=rms / fluct,
                mean_rel_difference=(sum(b) / len(b) - mean) / mean)


def write_nodes(nodes):
    """MoorDyn's static shape, fhsim's frame: the nodes both runs start from."""
    with open(os.path.join(REFERENCE, "wd0050_initial_nodes.csv"), "w") as f:
        f.write("x,y,z\n")
        for x, y, z in nodes:
            f.write("%.17g,%.17g,%.17g\n" % (x, y, -z))


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--cases", default="regular,jonswap")
    p.add_argument("--duration", type=float, default=None,
                   help="simulated seconds (default: the fixture's, 60 regular and 40 jonswap)")
    p.add_argument("--cfl", type=float, default=0.1)
    p.add_argument("--reference", action="store_true", help="write MoorDyn's series to fixtures/sea/moordyn/")
    p.add_argument("--make-components", action="store_true")
    p.add_argument("--static", action="store_true", help="MoorDyn's static shape only (to fixtures/sea/moordyn/)")
    p.add_argument("--json", help="write the figures here")
    a = p.parse_args()
    if a.make_components:
        make_components()
        return 0
    if a.static:
        _, _, nodes = run_moordyn(components("regular"), 0.0, a.cfl)
        write_nodes(nodes)
        return 0
    out = {}
    for case in a.cases.split(","):
        comps = components(case)
        duration = a.duration or DURATION[case]
        md, md_wall, nodes = run_moordyn(comps, duration, a.cfl)
        fh, st = run_fhsim(case, duration, nodes)
        m = metrics(md, fh)
        m.update(moordyn_wall_s=md_wall, fhsim_wall_s=st["wall_s"], speedup=md_wall / st["wall_s"],
                 fhsim_steps=st["steps"], components=len(comps), duration_s=duration)
        out[case] = m
        print("%s (%d components, %g s): RMS difference %.4g N = %.2f %% of MoorDyn's fluctuation "
              "(%.4g N RMS); means %.6g N (MoorDyn) and %.6g N (fhsim), %+.3f %%; wall %.2f s (MoorDyn) "
              "against %.3f s (fhsim, %d steps): %.1fx"
              % (case, len(comps), duration, m["rms_difference"], 100 * m["rms_over_fluctuation"],
                 m["moordyn_fluctuation_rms"], m["moordyn_mean"], m["fhsim_mean"],
                 100 * m["mean_rel_difference"], md_wall, st["wall_s"], m["fhsim_steps"], m["speedup"]))
        if a.reference:
            os.makedirs(REFERENCE, exist_ok=True)
            with open(os.path.join(REFERENCE, "wd0050_%s.csv" % case), "w") as f:
                f.write("time,seg_tension\n")
                for t, ten in md:
                    f.write("%.6f,%.10e\n" % (t, ten))
            write_nodes(nodes)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
