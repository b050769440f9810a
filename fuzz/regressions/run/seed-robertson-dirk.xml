<?xml version="1.0" encoding="UTF-8"?>
<!-- Robertson's kinetics to t = 4e10 with Method="DIRK" and fhsim's defaults (the SUNDIALS 7.x
     default order-4 table ESDIRK436L2SA_6_3_4), where ARKODE 6.4.1's settings fail. -->
<Contents>
  <OBJECTS>
    <Lib LibName="base" SimObject="Equations" Name="rober">
      <State Name="y1" Initial="1" Rate="-0.04*y1 + 1e4*y2*y3"/>
      <State Name="y2" Initial="0" Rate="-(-0.04*y1 + 1e4*y2*y3) - 3e7*y2*y2"/>
      <State Name="y3" Initial="0" Rate="3e7*y2*y2"/>
    </Lib>
  </OBJECTS>
  <SIMULATION>
    <Timing TStart="0" TEnd="4e10"/>
    <Integrator Method="DIRK">
      <LinearSolver Type="DENSE"/>
      <Tolerances RelTol="1e-6" AbsTol="1e-10"></Tolerances>
      <SundialsExtra ARKodeSetMaxNumSteps="100000000"/>
    </Integrator>
  </SIMULATION>
  <OBSERVERS>
    <Observer Type="Csv" File="robertson.csv" TOutput="4e10" States="all"/>
  </OBSERVERS>
</Contents>
