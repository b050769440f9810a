<Contents>
  <OBJECTS>
    <Lib LibName="base" SimObject="Body/Mass" Name="M1" Mass="1"/>
    <Lib LibName="base" SimObject="Body/Mass" Name="M2" Mass="1"/>
    <Lib LibName="base" SimObject="Spring" Name="S" Stiffness="10" Damping="0.1" RestLength="1"/>
  </OBJECTS>
  <INTERCONNECTIONS>
    <Connection S.PosA="M1.Pos" S.PosB="M2.Pos" S.VelA="M1.Vel" S.VelB="M2.Vel"/>
    <Connection M1.Force="S.ForceA" M2.Force="S.ForceB"/>
  </INTERCONNECTIONS>
  <INITIALIZATION>
    <InitialCondition M1.Pos="0,0,0" M1.Vel="0,0,0" M2.Pos="0,0,1" M2.Vel="0,0,0"/>
  </INITIALIZATION>
  <SIMULATION>
    <Timing TStart="0" TEnd="10"/>
    <Integrator Method="BackwardEuler_i" Defaults="SUNDIALS-6.4.1">
      <StepControl FixedStep="0.01"/>
    </Integrator>
  </SIMULATION>
  <OBSERVERS>
    <Observer Type="Csv" File="out.csv" TOutput="0:0.1:10" States="all"/>
  </OBSERVERS>
</Contents>
