<?xml version="1.0" encoding="UTF-8"?>
<Contents>
  <OBJECTS>
    <Lib LibName="base" SimObject="Body/Mass" Name="M1" Mass="1"/>
  </OBJECTS>
  <INTERCONNECTIONS>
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
