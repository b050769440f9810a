#!/usr/bin/env python3
"""Writes the mass-spring fixtures in fixtures/ (python3 tools/gen_fixtures.py).

Chains hang from a fixed point at the origin; the frame is North-East-Down, so gravity
pulls along +z and the chain hangs towards positive z.
"""
import os

HERE = os.path.dirname(os.path.abspath(__file__))
FIX = os.path.join(HERE, "..", "fixtures")


def chain(n, *, mass=1.0, k=100.0, c=2.0, rest=1.0, t_end=10.0, h=0.01, solver="dense",
          observers=True, closed=False, extra_solver_attrs=""):
    """n masses in a line (or a ring for closed=True, anchored at mass 1 by one spring)."""
    lines = ['<?xml version="1.0" encoding="UTF-8"?>', "<Contents>", "  <OBJECTS>"]
    for i in range(1, n + 1):
        lines.append(f'    <Lib LibName="base" SimObject="Body/Mass" Name="M{i}" Mass="{mass}"/>')
    n_springs = n + 1 if closed else n
    for i in range(n_springs):
        lines.append(
            f'    <Lib LibName="base" SimObject="Spring" Name="S{i}" Stiffness="{k}" Damping="{c}" RestLength="{rest}"/>'
        )
    lines += ["  </OBJECTS>", "  <INTERCONNECTIONS>"]
    # Spring S0 ties M1 to the anchor; spring Si (i >= 1) joins M_i and M_{i+1}; for a ring,
    # the last spring joins M_n back to M1.
    lines.append('    <Connection S0.PosA="0,0,0" S0.VelA="0,0,0" S0.PosB="M1.Pos" S0.VelB="M1.Vel"/>')
    for i in range(1, n_springs):
        a = i
        b = i + 1 if i < n else 1
        lines.append(
            f'    <Connection S{i}.PosA="M{a}.Pos" S{i}.VelA="M{a}.Vel" S{i}.PosB="M{b}.Pos" S{i}.VelB="M{b}.Vel"/>'
        )
    for i in range(1, n + 1):
        terms = []
        for s in range(n_springs):
            a = 0 if s == 0 else s
            b = 1 if s == 0 else (s + 1 if s < n else 1)
            if b == i:
                terms.append(f"S{s}.ForceB")
            if a == i:
                terms.append(f"S{s}.ForceA")
        lines.append(f'    <Connection M{i}.Force="{" + ".join(terms)}"/>')
    lines += ["  </INTERCONNECTIONS>", "  <INITIALIZATION>"]
    for i in range(1, n + 1):
        if closed:
            import math
            ang = 2 * math.pi * (i - 1) / n
            r = rest * n / (2 * math.pi)
            pos = f"{r * math.cos(ang) - r:.12g},{r * math.sin(ang):.12g},0"
        else:
            pos = f"{0.2 * i:.12g},0,{rest * i:.12g}"
        lines.append(f'    <InitialCondition M{i}.Pos="{pos}" M{i}.Vel="0,0,0"/>')
    lines += [
        "  </INITIALIZATION>",
        "  <SIMULATION>",
        f'    <Timing TStart="0" TEnd="{t_end}"/>',
        '    <Integrator Method="BackwardEuler_i">',
        f'      <LinearSolver Type="{solver}"{extra_solver_attrs}/>',
        f'      <StepControl FixedStep="{h}"/>',
        "    </Integrator>",
        "  </SIMULATION>",
    ]
    if observers:
        lines += [
            "  <OBSERVERS>",
            f'    <Observer Type="Csv" File="positions.csv" TOutput="0:0.1:{t_end}" States="{", ".join(f"M{i}.Pos" for i in range(1, n + 1))}"/>',
            "  </OBSERVERS>",
        ]
    lines.append("</Contents>")
    return "\n".join(lines) + "\n"


def write(name, text):
    path = os.path.join(FIX, name)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as f:
        f.write(text)


if __name__ == "__main__":
    write("quickstart.xml", chain(10))
    # Long and damped: the static equilibrium test (tests/equilibrium.rs).
    write("hanging_chain.xml", chain(10, c=10.0, t_end=300.0, h=0.05, observers=False))
