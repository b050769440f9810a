<?xml version="1.0" encoding="UTF-8"?>
<Contents>
  <OBJECTS>
    <Lib LibName="bsae" SimObject="Body/Mass" Name="M1" Mass="1"/>
    <Lib LibName="base" SimObject="Spring" Name="S" Stiffness="10"/>
  </OBJECTS>
  <INTERCONNECTIONS>
    <Connection S.PosA="0,0,0" S.VelA="0,0,0" S.PosB="M1.Pos" S.VelB="M1.Vel"/>
    <Connection M1.Force="S.ForceB"/>
  </INTERCONNECTIONS>
  <INITIALIZATION>
    <InitialCondition M1.Pos="0,0,1" M1.Vel="0,0,0"/>
  </INITIALIZATION>
  <SIMULATION>
    <Timing TStart="0" TEnd="1"/>
    <Integrator Method="BackwardEuler_i">
      <LinearSolver Type="dense"/>
      <StepControl FixedStep="0.1"/>
    </Integrator>
  </SIMULATION>
</Contents>
