#!/usr/bin/env python3
"""Reference run of ONE MoorDyn v2 mooring line (via the `moordyn` PyPI wheel).

Writes a MoorDyn v2 input file into a (temporary or given) directory, builds
the system with the `moordyn` Python wrapper, runs MoorDyn's static initial
condition solver, prints the fairlead and anchor force vectors, then drives the
fairlead (a Coupled point) in surge x(t) = A r(t) sin(2 pi t / T), with the
amplitude ramped in over the first `ramp` seconds, r = (1 - cos(pi min(t, ramp)/ramp))/2
(the motion of fixtures/marine/mooring_line_1000.xml), and writes the fairlead
tension magnitude to a CSV file.

Geometry / defaults (z up, seabed at z = -depth):
  anchor   : Fixed point   at (anchor_x, 0, -depth)  = (-180, 0, -50)
  fairlead : Coupled point at (0, 0, fair_z)          = (0, 0, -1)
             (1 m below the surface: MoorDyn takes a segment crossing z = 0 as
             partly dry, which fhsim's Cable does not model)
  line     : L = 200 m, d = 0.1 m, w = 150 kg/m, EA = 5e8 N, BA = -0.8
             (negative = damping ratio), EI = 0, Cdn = 2.0, Cdt = 0.4,
             Can = 1.0, Cat = 0.0
  water    : rho = 1025, g = 9.80665, no waves, no current
  seabed   : kBot = 3e6 Pa/m, cBot = 3e5 Pa s/m, friction off (--mu 0)

Usage:
  python3 run_moordyn.py [--config params.json] [--nseg N] [--duration S]
                         [--csv OUT.csv] [--workdir DIR] [options...]

  --config FILE      JSON object whose keys are any of the long option names
                     below with '-' replaced by '_' (e.g. {"nseg": 1000,
                     "ea": 5e8, "mu": 0.5}); explicit command-line flags win.
  --nseg N           number of segments (default 1000)
  --duration S       length of the forced-motion time series (default 100 s)
  --amp A --period T --ramp R
                     surge amplitude / period / ramp time (default 5 m, 20 s,
                     20 s); the coupled point is given x = A r sin(wt) and its
                     exact derivative
  --out-dt DT        CSV output interval (default 0.1 s)
  --csv FILE         CSV path, columns `time,tension` (default: tension.csv
                     in --workdir if given, else in the current directory)
  --extra-columns    append fx,fy,fz (force of the line on the fairlead
                     point) and seg_tension (|T+Td| of the top segment)
  --tension-def D    what `tension` is: "point" (default) = |force on the
                     coupled fairlead point| = |Fnet of line node N|, i.e.
                     top-segment tension+damping plus the end node's half
                     segment wet weight, drag and seabed force (this is what
                     MoorDyn returns from Step() and writes as TenB/FairTen);
                     "segment" = |T[N-1] + Td[N-1]| (GetLineFairTen)
  --dtm DT           force MoorDyn's internal step dtM (default: MoorDyn's
                     own CFL rule, dtM = CFL * 2 pi / sqrt(k/m),
                     k = EA N / L, m = w L / N, CFL = 0.5).  NOTE: with the
                     default CFL 0.5 this line blows up (NaN) under RK2; use
                     --cfl 0.1 (dtM = 6.88e-5 s for N = 1000) for real runs.
  --cfl C            CFL factor instead of the default 0.5 (ignored by
                     MoorDyn if --dtm is given)
  --tscheme NAME     MoorDyn time scheme (default RK2, MoorDyn's default)
  --coupling-dt DT   interval between Step() calls (where the fairlead
                     kinematics are re-imposed; MoorDyn moves the point
                     linearly, r = x0 + v0 t, inside one call).  "auto"
                     (default) = out_dt / ceil(out_dt / dtM), i.e. one call per
                     internal step (effective internal step <= dtM, divides
                     out_dt exactly).  Give e.g. 0.1 to let MoorDyn substep.
  --mu MU            seabed friction coefficient (FrictionCoefficient,
                     default 0 = off); --fricdamp (default 200) and
                     --statdynfricscale (default 1) are MoorDyn's other knobs
  --depth, --anchor-x, --fair-z, --length, --diam, --mass, --ea, --ba,
  --cdn, --cdt, --can, --cat, --rho, --g, --kbot, --cbot
                     physical parameters (defaults above)
  --tmax-ic, --thresh-ic, --dt-ic, --ic-dynamic
                     MoorDyn IC-solver options (defaults: MoorDyn's own,
                     TmaxIC 120 s, threshIC 0.001, dtIC 1 s, stationary solver)
  --static-only      stop after the static solve
  --static-json FILE also write the static results (forces, node positions
                     and settings) to a JSON file
  --workdir DIR      keep the input file (and MoorDyn's output) in DIR
                     instead of a deleted temporary directory
  --verbose          let MoorDyn print its log messages

Printed: static fairlead/anchor force vectors (N), the dtM/CFL MoorDyn chose,
and the wall time of the time-stepping loop only (time.perf_counter()).

Requires: pip install moordyn   (tested with moordyn 2.7.2)
"""

import argparse
import json
import math
import os
import shutil
import sys
import tempfile
import time

DEFAULTS = dict(
    nseg=1000,
    duration=100.0,
    amp=5.0,
    period=20.0,
    ramp=20.0,
    out_dt=0.1,
    csv=None,
    extra_columns=False,
    tension_def="point",
    dtm=None,
    cfl=None,
    tscheme=None,
    coupling_dt="auto",
    mu=0.0,
    fricdamp=200.0,
    statdynfricscale=1.0,
    depth=50.0,
    anchor_x=-180.0,
    fair_z=-1.0,
    length=200.0,
    diam=0.1,
    mass=150.0,
    ea=5.0e8,
    ba=-0.8,
    cdn=2.0,
    cdt=0.4,
    can=1.0,
    cat=0.0,
    rho=1025.0,
    g=9.80665,
    kbot=3.0e6,
    cbot=3.0e5,
    tmax_ic=None,
    thresh_ic=None,
    dt_ic=None,
    ic_dynamic=False,
    static_only=False,
    static_json=None,
    workdir=None,
    verbose=False,
)


def parse_args(argv):
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--config", help="JSON file with parameter overrides")
    for key, val in DEFAULTS.items():
        flag = "--" + key.replace("_", "-")
        if isinstance(val, bool):
            p.add_argument(flag, dest=key, action="store_true", default=None)
        elif key in ("csv", "static_json", "workdir", "tension_def", "tscheme",
                     "coupling_dt"):
            p.add_argument(flag, dest=key, type=str, default=None)
        elif key == "nseg":
            p.add_argument(flag, dest=key, type=int, default=None)
        else:
            p.add_argument(flag, dest=key, type=float, default=None)
    ns = p.parse_args(argv)
    cfg = dict(DEFAULTS)
    if ns.config:
        with open(ns.config) as fh:
            user = json.load(fh)
        unknown = set(user) - set(DEFAULTS)
        if unknown:
            p.error("unknown keys in %s: %s" % (ns.config, sorted(unknown)))
        cfg.update(user)
    for key in DEFAULTS:
        v = getattr(ns, key)
        if v is not None:
            cfg[key] = v
    cfg["nseg"] = int(cfg["nseg"])
    if cfg["tension_def"] not in ("point", "segment"):
        p.error("--tension-def must be 'point' or 'segment'")
    return cfg


def input_file_text(c):
    opts = [
        ("0", "writeLog", "no log file"),
        ("%.10g" % c["g"], "g", "gravity (m/s^2)"),
        ("%.10g" % c["rho"], "WtrDnsty", "water density (kg/m^3)"),
        ("%.10g" % c["depth"], "WtrDpth", "water depth (m)"),
        ("%.10g" % c["kbot"], "kBot", "bottom stiffness (Pa/m)"),
        ("%.10g" % c["cbot"], "cBot", "bottom damping (Pa-s/m)"),
        ("%.10g" % c["mu"], "FrictionCoefficient", "seabed friction coefficient"),
        ("%.10g" % c["fricdamp"], "FricDamp", "friction damping scale"),
        ("%.10g" % c["statdynfricscale"], "StatDynFricScale", "static/dynamic ratio"),
        ("1" if c["ic_dynamic"] else "0", "ICgenDynamic", "0 = stationary IC solver"),
        ("1", "disableOutput", "no .out files / console time"),
        ("1", "disableOutTime", "no console time print"),
    ]
    if c["dtm"] is not None:
        opts.append(("%.10g" % c["dtm"], "dtM", "internal time step (s)"))
    if c["cfl"] is not None:
        opts.append(("%.10g" % c["cfl"], "CFL", "CFL factor"))
    if c["tscheme"]:
        opts.append((c["tscheme"], "tScheme", "time integrator"))
    if c["tmax_ic"] is not None:
        opts.append(("%.10g" % c["tmax_ic"], "TmaxIC", "max IC time (s)"))
    if c["thresh_ic"] is not None:
        opts.append(("%.10g" % c["thresh_ic"], "threshIC", "IC threshold (-)"))
    if c["dt_ic"] is not None:
        opts.append(("%.10g" % c["dt_ic"], "dtIC", "IC check interval (s)"))

    lines = [
        "--------------------- MoorDyn Input File ------------------------------------",
        "Single line generated by run_moordyn.py",
        "----------------------- LINE TYPES ------------------------------------------",
        "TypeName   Diam    Mass/m     EA         BA/-zeta    EI         Cd     Ca     CdAx    CaAx",
        "(name)     (m)     (kg/m)     (N)        (N-s/-)     (N-m^2)    (-)    (-)    (-)     (-)",
        "line  %.10g  %.10g  %.10g  %.10g  0.0  %.10g  %.10g  %.10g  %.10g"
        % (c["diam"], c["mass"], c["ea"], c["ba"], c["cdn"], c["can"], c["cdt"], c["cat"]),
        "---------------------- POINT PROPERTIES --------------------------------",
        "ID    Type      X       Y       Z       Mass   Volume  CdA    Ca",
        "(#)   (-)       (m)     (m)     (m)     (kg)   (m^3)   (m^2)  (-)",
        "1     Fixed    %.10g  0.0  %.10g  0  0  0  0" % (c["anchor_x"], -c["depth"]),
        "2     Coupled  0.0  0.0  %.10g  0  0  0  0" % c["fair_z"],
        "---------------------- LINES ----------------------------------------",
        "ID   LineType   AttachA  AttachB  UnstrLen  NumSegs  LineOutputs",
        "(#)   (name)     (#)      (#)       (m)       (-)     (-)",
        "1     line       1        2        %.10g   %d   -" % (c["length"], c["nseg"]),
        "---------------------- OPTIONS -----------------------------------------",
    ]
    for val, name, desc in opts:
        lines.append("%-16s %-20s %s" % (val, name, desc))
    lines.append("------------------------- need this line --------------------------------------")
    return "\n".join(lines) + "\n"


def norm(v):
    return math.sqrt(sum(x * x for x in v))


def main(argv=None):
    c = parse_args(sys.argv[1:] if argv is None else argv)
    import moordyn
    import cmoordyn  # the wrapper's GetDt/GetCFL forget to return; call directly

    tmp = None
    if c["workdir"]:
        wd = os.path.abspath(c["workdir"])
        os.makedirs(wd, exist_ok=True)
    else:
        tmp = tempfile.mkdtemp(prefix="moordyn_run_")
        wd = tmp
    infile = os.path.join(wd, "line.txt")
    with open(infile, "w") as fh:
        fh.write(input_file_text(c))

    csv_path = c["csv"] or (os.path.join(wd, "tension.csv") if c["workdir"]
                            else "tension.csv")
    try:
        system = moordyn.Create(infile)
        if not c["verbose"]:
            moordyn.SetVerbosity(system, moordyn.LEVEL_ERR)
        x0 = [0.0, 0.0, c["fair_z"]]
        v0 = [0.0, 0.0, 0.0]
        t_ic = time.perf_counter()
        err = moordyn.Init(system, x0, v0)
        t_ic = time.perf_counter() - t_ic
        if err:
            raise RuntimeError("MoorDyn Init failed with code %s" % err)
        dtm = cmoordyn.get_dt(system)
        cfl = cmoordyn.get_cfl(system)
        line = moordyn.GetLine(system, 1)
        anchor = moordyn.GetPoint(system, 1)
        fair = moordyn.GetPoint(system, 2)
        n = c["nseg"]

        f_fair_pt = list(moordyn.GetPointForce(fair))
        f_fair_node = list(moordyn.GetLineNodeForce(line, n))
        f_anch_node = list(moordyn.GetLineNodeForce(line, 0))
        t_fair = list(moordyn.GetLineNodeTen(line, n))
        t_anch = list(moordyn.GetLineNodeTen(line, 0))
        # A Step with dt = 0 just returns the stored coupled-point forces.
        f_step0 = list(moordyn.Step(system, x0, v0, 0.0, 0.0))

        print("N = %d segments, IC (static) solve wall time %.3f s" % (n, t_ic))
        print("dtM = %.6e s (CFL = %.4f)" % (dtm, cfl))
        fmt = "  [%+.6e, %+.6e, %+.6e] N   |F| = %.6e N"
        print("Static fairlead force on coupled point (GetPointForce = line Fnet[N]):")
        print(fmt % tuple(f_fair_pt + [norm(f_fair_pt)]))
        print("Static fairlead top-segment tension T[N-1]+Td[N-1] (GetLineNodeTen(N)):")
        print(fmt % tuple(t_fair + [norm(t_fair)]))
        print("Static anchor-node net force Fnet[0] (GetLineNodeForce(0)):")
        print(fmt % tuple(f_anch_node + [norm(f_anch_node)]))
        print("Static anchor bottom-segment tension T[0]+Td[0] (GetLineNodeTen(0)):")
        print(fmt % tuple(t_anch + [norm(t_anch)]))

        if c["static_json"]:
            nodes = [list(moordyn.GetLineNodePos(line, i)) for i in range(n + 1)]
            with open(c["static_json"], "w") as fh:
                json.dump(dict(config=c, dtM=dtm, cfl=cfl,
                               fair_point_force=f_fair_pt,
                               fair_node_force=f_fair_node,
                               fair_segment_tension=t_fair,
                               anchor_node_force=f_anch_node,
                               anchor_segment_tension=t_anch,
                               step0_force=f_step0,
                               node_positions=nodes), fh, indent=1)
        if c["static_only"]:
            moordyn.Close(system)
            return 0

        # ---------------- forced surge motion ----------------
        out_dt = c["out_dt"]
        n_out = int(round(c["duration"] / out_dt))
        if c["coupling_dt"] in (None, "auto"):
            sub = max(1, int(math.ceil(out_dt / dtm - 1e-9)))
        else:
            cdt = float(c["coupling_dt"])
            sub = max(1, int(round(out_dt / cdt)))
        h = out_dt / sub
        w = 2.0 * math.pi / c["period"]
        A = c["amp"]
        zf = c["fair_z"]

        def tension_of(f):
            if c["tension_def"] == "point":
                return norm(f)
            return moordyn.GetLineFairTen(line)

        rows = []
        f = f_step0
        rows.append((0.0, tension_of(f), f, moordyn.GetLineFairTen(line)))
        step = moordyn.Step
        t = 0.0
        k = 0
        wall = time.perf_counter()
        try:
            for i in range(1, n_out + 1):
                for _ in range(sub):
                    t = k * h
                    ramp = c["ramp"]
                    tr = min(t, ramp)
                    r = 0.5 * (1.0 - math.cos(math.pi * tr / ramp))
                    dr = 0.5 * math.pi / ramp * math.sin(math.pi * tr / ramp)
                    x = [A * r * math.sin(w * t), 0.0, zf]
                    v = [A * (dr * math.sin(w * t) + r * w * math.cos(w * t)), 0.0, 0.0]
                    f = step(system, x, v, t, h)
                    k += 1
                rows.append((k * h, tension_of(f), f, moordyn.GetLineFairTen(line)))
        except RuntimeError as exc:
            print("MoorDyn failed at t = %.5f s (%s) with dtM = %.6e s, CFL = %.4f."
                  % (k * h, exc, dtm, cfl), file=sys.stderr)
            print("MoorDyn's default CFL = 0.5 is unstable with RK2 for stiff, "
                  "damped lines like this one; retry with e.g. --cfl 0.1 "
                  "(or --dtm).", file=sys.stderr)
            moordyn.Close(system)
            return 2
        wall = time.perf_counter() - wall

        with open(csv_path, "w") as fh:
            if c["extra_columns"]:
                fh.write("time,tension,fx,fy,fz,seg_tension\n")
                for tt, ten, ff, st in rows:
                    fh.write("%.6f,%.10e,%.10e,%.10e,%.10e,%.10e\n"
                             % (tt, ten, ff[0], ff[1], ff[2], st))
            else:
                fh.write("time,tension\n")
                for tt, ten, _ff, _st in rows:
                    fh.write("%.6f,%.10e\n" % (tt, ten))

        tens = [r[1] for r in rows]
        print("Time series: %.3f s simulated, %d Step() calls of %.6e s "
              "(dtM = %.6e s, %d call(s) per %.3g s output)"
              % (k * h, k, h, dtm, sub, out_dt))
        print("Tension (%s): min %.6e  max %.6e  final %.6e N"
              % (c["tension_def"], min(tens), max(tens), tens[-1]))
        print("MoorDyn stepping wall time: %.3f s" % wall)
        print("CSV written to %s" % csv_path)
        moordyn.Close(system)
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
