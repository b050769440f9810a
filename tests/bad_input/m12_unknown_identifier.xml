<?xml version="1.0" encoding="UTF-8"?>
<Contents>
  <OBJECTS>
    <Lib LibName="base" SimObject="Equations" Name="E">
      <State Name="y" Initial="1" Rate="-k*y + z"/>
    </Lib>
  </OBJECTS>
  <INTERCONNECTIONS>
  </INTERCONNECTIONS>
  <INITIALIZATION>
  </INITIALIZATION>
  <SIMULATION>
    <Timing TStart="0" TEnd="1"/>
    <Integrator Method="BackwardEuler_i">
      <LinearSolver Type="dense"/>
      <StepControl FixedStep="0.1"/>
    </Integrator>
  </SIMULATION>
</Contents>
