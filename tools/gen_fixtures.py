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


def graph(masses, springs, *, t_end=2.0, h=0.01, solver="auto", k=100.0, c=2.0, rest=1.0, mass=1.0):
    """Masses at given initial positions joined by springs; a spring end None is the origin.

    masses: list of (name, (x, y, z)); springs: list of (a, b) with a/b a mass name or None.
    """
    lines = ['<?xml version="1.0" encoding="UTF-8"?>', "<Contents>", "  <OBJECTS>"]
    for name, _ in masses:
        lines.append(f'    <Lib LibName="base" SimObject="Body/Mass" Name="{name}" Mass="{mass}"/>')
    for s_i, _ in enumerate(springs):
        lines.append(
            f'    <Lib LibName="base" SimObject="Spring" Name="S{s_i}" Stiffness="{k}" Damping="{c}" RestLength="{rest}"/>'
        )
    lines += ["  </OBJECTS>", "  <INTERCONNECTIONS>"]
    forces = {name: [] for name, _ in masses}
    for s_i, (a, b) in enumerate(springs):
        pa, va = ("0,0,0", "0,0,0") if a is None else (f"{a}.Pos", f"{a}.Vel")
        lines.append(f'    <Connection S{s_i}.PosA="{pa}" S{s_i}.VelA="{va}" S{s_i}.PosB="{b}.Pos" S{s_i}.VelB="{b}.Vel"/>')
        if a is not None:
            forces[a].append(f"S{s_i}.ForceA")
        forces[b].append(f"S{s_i}.ForceB")
    for name, _ in masses:
        src = " + ".join(forces[name]) if forces[name] else "0,0,0"
        lines.append(f'    <Connection {name}.Force="{src}"/>')
    lines += ["  </INTERCONNECTIONS>", "  <INITIALIZATION>"]
    for name, (x, y, z) in masses:
        lines.append(f'    <InitialCondition {name}.Pos="{x:.12g},{y:.12g},{z:.12g}" {name}.Vel="0,0,0"/>')
    lines += [
        "  </INITIALIZATION>",
        "  <SIMULATION>",
        f'    <Timing TStart="0" TEnd="{t_end}"/>',
        '    <Integrator Method="BackwardEuler_i">',
        f'      <LinearSolver Type="{solver}"/>',
        f'      <StepControl FixedStep="{h}"/>',
        "    </Integrator>",
        "  </SIMULATION>",
        "</Contents>",
    ]
    return "\n".join(lines) + "\n"


def line_of(prefix, n, start, direction):
    return [(f"{prefix}{i}", tuple(start[d] + (i + 1) * direction[d] for d in range(3))) for i in range(n)]


def topologies():
    """Multi-object topologies of Body/Mass + Spring (tests/linear_solvers.rs)."""
    import math
    out = {}
    main = line_of("M", 12, (0, 0, 0), (0.3, 0, 1))
    chain_springs = [(None, "M0")] + [(f"M{i}", f"M{i+1}") for i in range(11)]
    out["chain12.xml"] = graph(main, chain_springs)
    n = 12
    ring = [(f"M{i}", (3 * math.cos(2 * math.pi * i / n), 3 * math.sin(2 * math.pi * i / n), 1.0)) for i in range(n)]
    out["ring12.xml"] = graph(ring, [(None, "M0")] + [(f"M{i}", f"M{(i+1) % n}") for i in range(n)])
    branch = line_of("B", 3, (0.9, 0, 3), (1, 0, 0.5))
    out["tjunction.xml"] = graph(main + branch, chain_springs + [("M2", "B0"), ("B0", "B1"), ("B1", "B2")])
    branch2 = line_of("C", 3, (-0.9, 0, 5), (-1, 0, 0.5))
    out["psijunction.xml"] = graph(
        main + branch + branch2,
        chain_springs + [("M2", "B0"), ("B0", "B1"), ("B1", "B2"), ("M6", "C0"), ("C0", "C1"), ("C1", "C2")],
    )
    g1 = line_of("A", 4, (0, 0, 0), (0.2, 0, 1))
    g2 = line_of("B", 5, (0, 0, 0), (-0.2, 0.1, 1))
    out["groups.xml"] = graph(
        g1 + g2,
        [(None, "A0")] + [(f"A{i}", f"A{i+1}") for i in range(3)] + [(None, "B0")] + [(f"B{i}", f"B{i+1}") for i in range(4)],
    )
    return out


def single_object(lib, t_end=1.0, h=0.01, solver="auto", connections=""):
    inter = f"  <INTERCONNECTIONS>\n    {connections}\n  </INTERCONNECTIONS>\n" if connections else ""
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<Contents>
  <OBJECTS>
    {lib}
  </OBJECTS>
{inter}  <SIMULATION>
    <Timing TStart="0" TEnd="{t_end}"/>
    <Integrator Method="BackwardEuler_i">
      <LinearSolver Type="{solver}"/>
      <StepControl FixedStep="{h}"/>
    </Integrator>
  </SIMULATION>
</Contents>
"""


def write(name, text):
    path = os.path.join(FIX, name)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as f:
        f.write(text)


if __name__ == "__main__":
    write("quickstart.xml", chain(10))
    # Long and damped: the static equilibrium test (tests/equilibrium.rs).
    write("hanging_chain.xml", chain(10, c=10.0, t_end=300.0, h=0.05, observers=False))
    for name, text in topologies().items():
        write("topology/" + name, text)
    write("topology/net6x6.xml", single_object(
        '<Lib LibName="base" SimObject="NetPanel" Name="net" Rows="6" Cols="6" Stiffness="200" Spacing="1" NodeMass="0.5" Damping="1"/>'))
    write("topology/cable_ring.xml", single_object(
        '<Lib LibName="base" SimObject="Cable" Name="ring" Nodes="12" Closed="true" Stiffness="500" SegmentLength="1" NodeMass="1" Damping="2"/>'))
    write("topology/cable.xml", single_object(
        '<Lib LibName="base" SimObject="Cable" Name="line" Nodes="20" Stiffness="500" SegmentLength="1" NodeMass="1" Damping="2" InitialB="15,0,0"/>',
        connections='<Connection line.PositionA="0,0,0" line.PositionB="15,0,0"/>'))
    write("topology/dense5.xml", single_object("""<Lib LibName="base" SimObject="Equations" Name="d">
      <State Name="a" Initial="1" Rate="-3*a + sin(b) + 0.5*c*d - e"/>
      <State Name="b" Initial="0.5" Rate="a - 4*b + 0.2*c^2 + 0.1*d + 0.3*e"/>
      <State Name="c" Initial="-0.2" Rate="0.3*a*b - 5*c + d - 0.2*e"/>
      <State Name="d" Initial="0.1" Rate="a + b - c - 2*d + 0.5*e"/>
      <State Name="e" Initial="0.7" Rate="0.1*a - b + c*d - 3*e"/>
    </Lib>"""))
