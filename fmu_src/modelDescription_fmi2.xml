<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="TwoLinkArm" guid="@INSTANTIATION_TOKEN@"
  description="Two-link planar arm in a vertical plane with payload, friction and disturbance (Burkan and Mutlu, Robotica 2022, eq. 1); RK4 sub-steps of at most h_max."
  version="@VERSION@" generationTool="fmu_src/build.py" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="TwoLinkArm" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0">
    <SourceFiles>
      <File name="model.c"/>
      <File name="integrator.c"/>
      <File name="fmi2_wrapper.c"/>
    </SourceFiles>
  </CoSimulation>
  <UnitDefinitions>
    <Unit name="rad">
      <BaseUnit rad="1"/>
    </Unit>
    <Unit name="rad/s">
      <BaseUnit rad="1" s="-1"/>
    </Unit>
    <Unit name="rad/s2">
      <BaseUnit rad="1" s="-2"/>
    </Unit>
    <Unit name="N.m">
      <BaseUnit kg="1" m="2" s="-2"/>
    </Unit>
    <Unit name="N.m.s/rad">
      <BaseUnit kg="1" m="2" s="-1" rad="-1"/>
    </Unit>
    <Unit name="kg">
      <BaseUnit kg="1"/>
    </Unit>
    <Unit name="m">
      <BaseUnit m="1"/>
    </Unit>
    <Unit name="kg.m2">
      <BaseUnit kg="1" m="2"/>
    </Unit>
    <Unit name="m/s2">
      <BaseUnit m="1" s="-2"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusError" description="Errors: bad parameters, a non-finite state, misuse of the FMI API"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.0001"/>
  <ModelVariables>
    <!-- index 1 -->
    <ScalarVariable name="time" valueReference="0" description="simulation time" causality="independent" variability="continuous">
      <Real unit="s"/>
    </ScalarVariable>
    <!-- index 2, value reference 1 -->
    <ScalarVariable name="tau1" valueReference="1" description="actuator torque of joint 1, held over a communication step" causality="input" variability="continuous">
      <Real unit="N.m" start="0"/>
    </ScalarVariable>
    <!-- index 3, value reference 2 -->
    <ScalarVariable name="tau2" valueReference="2" description="actuator torque of joint 2, held over a communication step" causality="input" variability="continuous">
      <Real unit="N.m" start="0"/>
    </ScalarVariable>
    <!-- index 4, value reference 3 -->
    <ScalarVariable name="d_ext1" valueReference="3" description="external disturbance torque on joint 1, added to the built-in one" causality="input" variability="continuous">
      <Real unit="N.m" start="0"/>
    </ScalarVariable>
    <!-- index 5, value reference 4 -->
    <ScalarVariable name="d_ext2" valueReference="4" description="external disturbance torque on joint 2, added to the built-in one" causality="input" variability="continuous">
      <Real unit="N.m" start="0"/>
    </ScalarVariable>
    <!-- index 6, value reference 5 -->
    <ScalarVariable name="q1" valueReference="5" description="angle of joint 1, from the horizontal" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- index 7, value reference 6 -->
    <ScalarVariable name="q2" valueReference="6" description="angle of joint 2, relative to link 1" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- index 8, value reference 7 -->
    <ScalarVariable name="dq1" valueReference="7" description="velocity of joint 1" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- index 9, value reference 8 -->
    <ScalarVariable name="dq2" valueReference="8" description="velocity of joint 2" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- index 10, value reference 9 -->
    <ScalarVariable name="ddq1" valueReference="9" description="acceleration of joint 1 at the end of the step (state, inputs and time at the communication point)" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s2"/>
    </ScalarVariable>
    <!-- index 11, value reference 10 -->
    <ScalarVariable name="ddq2" valueReference="10" description="acceleration of joint 2 at the end of the step (state, inputs and time at the communication point)" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s2"/>
    </ScalarVariable>
    <!-- index 12, value reference 11 -->
    <ScalarVariable name="tau_f1" valueReference="11" description="friction torque applied at joint 1" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- index 13, value reference 12 -->
    <ScalarVariable name="tau_f2" valueReference="12" description="friction torque applied at joint 2" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- index 14, value reference 13 -->
    <ScalarVariable name="tau_d1" valueReference="13" description="disturbance torque applied at joint 1 (built-in plus d_ext1)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- index 15, value reference 14 -->
    <ScalarVariable name="tau_d2" valueReference="14" description="disturbance torque applied at joint 2 (built-in plus d_ext2)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- index 16, value reference 15 -->
    <ScalarVariable name="m1" valueReference="15" description="mass of link 1 (Table II)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg" start="10"/>
    </ScalarVariable>
    <!-- index 17, value reference 16 -->
    <ScalarVariable name="m2" valueReference="16" description="mass of link 2 without payload (Table II)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg" start="5"/>
    </ScalarVariable>
    <!-- index 18, value reference 17 -->
    <ScalarVariable name="l1" valueReference="17" description="length of link 1" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="1"/>
    </ScalarVariable>
    <!-- index 19, value reference 18 -->
    <ScalarVariable name="l2" valueReference="18" description="length of link 2" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="1"/>
    </ScalarVariable>
    <!-- index 20, value reference 19 -->
    <ScalarVariable name="lc1" valueReference="19" description="distance of the centre of mass of link 1 from joint 1" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0.5"/>
    </ScalarVariable>
    <!-- index 21, value reference 20 -->
    <ScalarVariable name="lc2" valueReference="20" description="distance of the centre of mass of link 2 from joint 2" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0.5"/>
    </ScalarVariable>
    <!-- index 22, value reference 21 -->
    <ScalarVariable name="I1" valueReference="21" description="moment of inertia of link 1 about its centre of mass" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" start="0.8333333333333334"/>
    </ScalarVariable>
    <!-- index 23, value reference 22 -->
    <ScalarVariable name="I2" valueReference="22" description="moment of inertia of link 2 about its centre of mass" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" start="0.4166666666666667"/>
    </ScalarVariable>
    <!-- index 24, value reference 23 -->
    <ScalarVariable name="g" valueReference="23" description="gravitational acceleration (arm in a vertical plane)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s2" start="9.81"/>
    </ScalarVariable>
    <!-- index 25, value reference 24 -->
    <ScalarVariable name="m_load" valueReference="24" description="point payload at the tip of link 2, folded into link 2" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg" start="0"/>
    </ScalarVariable>
    <!-- index 26, value reference 25 -->
    <ScalarVariable name="fv1" valueReference="25" description="viscous friction coefficient of joint 1" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m.s/rad" start="0"/>
    </ScalarVariable>
    <!-- index 27, value reference 26 -->
    <ScalarVariable name="fv2" valueReference="26" description="viscous friction coefficient of joint 2" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m.s/rad" start="0"/>
    </ScalarVariable>
    <!-- index 28, value reference 27 -->
    <ScalarVariable name="fc1" valueReference="27" description="Coulomb friction torque of joint 1" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m" start="0"/>
    </ScalarVariable>
    <!-- index 29, value reference 28 -->
    <ScalarVariable name="fc2" valueReference="28" description="Coulomb friction torque of joint 2" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m" start="0"/>
    </ScalarVariable>
    <!-- index 30, value reference 29 -->
    <ScalarVariable name="fs1" valueReference="29" description="static (breakaway) friction torque of joint 1, the Stribeck peak" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m" start="0"/>
    </ScalarVariable>
    <!-- index 31, value reference 30 -->
    <ScalarVariable name="fs2" valueReference="30" description="static (breakaway) friction torque of joint 2, the Stribeck peak" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m" start="0"/>
    </ScalarVariable>
    <!-- index 32, value reference 31 -->
    <ScalarVariable name="v_s" valueReference="31" description="Stribeck velocity" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad/s" start="0.01"/>
    </ScalarVariable>
    <!-- index 33, value reference 32 -->
    <ScalarVariable name="v_t" valueReference="32" description="velocity scale of the smoothed sign tanh(dq/v_t)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad/s" start="0.001"/>
    </ScalarVariable>
    <!-- index 34, value reference 33 -->
    <ScalarVariable name="d_c1" valueReference="33" description="constant disturbance torque on joint 1" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m" start="0"/>
    </ScalarVariable>
    <!-- index 35, value reference 34 -->
    <ScalarVariable name="d_a1" valueReference="34" description="amplitude of the first disturbance sine on joint 1" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m" start="0"/>
    </ScalarVariable>
    <!-- index 36, value reference 35 -->
    <ScalarVariable name="d_w1" valueReference="35" description="frequency of the first disturbance sine on joint 1" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad/s" start="0"/>
    </ScalarVariable>
    <!-- index 37, value reference 36 -->
    <ScalarVariable name="d_b1" valueReference="36" description="amplitude of the second disturbance sine on joint 1" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m" start="0"/>
    </ScalarVariable>
    <!-- index 38, value reference 37 -->
    <ScalarVariable name="d_v1" valueReference="37" description="frequency of the second disturbance sine on joint 1" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad/s" start="0"/>
    </ScalarVariable>
    <!-- index 39, value reference 38 -->
    <ScalarVariable name="d_c2" valueReference="38" description="constant disturbance torque on joint 2" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m" start="0"/>
    </ScalarVariable>
    <!-- index 40, value reference 39 -->
    <ScalarVariable name="d_a2" valueReference="39" description="amplitude of the first disturbance sine on joint 2" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m" start="0"/>
    </ScalarVariable>
    <!-- index 41, value reference 40 -->
    <ScalarVariable name="d_w2" valueReference="40" description="frequency of the first disturbance sine on joint 2" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad/s" start="0"/>
    </ScalarVariable>
    <!-- index 42, value reference 41 -->
    <ScalarVariable name="d_b2" valueReference="41" description="amplitude of the second disturbance sine on joint 2" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m" start="0"/>
    </ScalarVariable>
    <!-- index 43, value reference 42 -->
    <ScalarVariable name="d_v2" valueReference="42" description="frequency of the second disturbance sine on joint 2" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad/s" start="0"/>
    </ScalarVariable>
    <!-- index 44, value reference 43 -->
    <ScalarVariable name="q1_start" valueReference="43" description="initial angle of joint 1" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" start="0"/>
    </ScalarVariable>
    <!-- index 45, value reference 44 -->
    <ScalarVariable name="q2_start" valueReference="44" description="initial angle of joint 2" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" start="0"/>
    </ScalarVariable>
    <!-- index 46, value reference 45 -->
    <ScalarVariable name="dq1_start" valueReference="45" description="initial velocity of joint 1" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad/s" start="0"/>
    </ScalarVariable>
    <!-- index 47, value reference 46 -->
    <ScalarVariable name="dq2_start" valueReference="46" description="initial velocity of joint 2" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad/s" start="0"/>
    </ScalarVariable>
    <!-- index 48, value reference 47 -->
    <ScalarVariable name="h_max" valueReference="47" description="largest internal RK4 sub-step" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" start="0.0001"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="6"/>
      <Unknown index="7"/>
      <Unknown index="8"/>
      <Unknown index="9"/>
      <Unknown index="10"/>
      <Unknown index="11"/>
      <Unknown index="12"/>
      <Unknown index="13"/>
      <Unknown index="14"/>
      <Unknown index="15"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="6"/>
      <Unknown index="7"/>
      <Unknown index="8"/>
      <Unknown index="9"/>
      <Unknown index="10"/>
      <Unknown index="11"/>
      <Unknown index="12"/>
      <Unknown index="13"/>
      <Unknown index="14"/>
      <Unknown index="15"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
