<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="TwoLinkArm" instantiationToken="@INSTANTIATION_TOKEN@"
  description="Two-link planar arm in a vertical plane with payload, friction and disturbance (Burkan and Mutlu, Robotica 2022, eq. 1); RK4 sub-steps of at most h_max."
  version="@VERSION@" generationTool="fmu_src/build.py" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="TwoLinkArm" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUState="true" canSerializeFMUState="true" hasEventMode="false" providesIntermediateUpdate="false"/>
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
    <Float64 name="time" valueReference="0" description="simulation time" causality="independent" variability="continuous" unit="s"/>
    <Float64 name="tau1" valueReference="1" description="actuator torque of joint 1, held over a communication step" causality="input" variability="continuous" unit="N.m" start="0"/>
    <Float64 name="tau2" valueReference="2" description="actuator torque of joint 2, held over a communication step" causality="input" variability="continuous" unit="N.m" start="0"/>
    <Float64 name="d_ext1" valueReference="3" description="external disturbance torque on joint 1, added to the built-in one" causality="input" variability="continuous" unit="N.m" start="0"/>
    <Float64 name="d_ext2" valueReference="4" description="external disturbance torque on joint 2, added to the built-in one" causality="input" variability="continuous" unit="N.m" start="0"/>
    <Float64 name="q1" valueReference="5" description="angle of joint 1, from the horizontal" causality="output" variability="continuous" initial="calculated" unit="rad"/>
    <Float64 name="q2" valueReference="6" description="angle of joint 2, relative to link 1" causality="output" variability="continuous" initial="calculated" unit="rad"/>
    <Float64 name="dq1" valueReference="7" description="velocity of joint 1" causality="output" variability="continuous" initial="calculated" unit="rad/s"/>
    <Float64 name="dq2" valueReference="8" description="velocity of joint 2" causality="output" variability="continuous" initial="calculated" unit="rad/s"/>
    <Float64 name="ddq1" valueReference="9" description="acceleration of joint 1 at the end of the step (state, inputs and time at the communication point)" causality="output" variability="continuous" initial="calculated" unit="rad/s2"/>
    <Float64 name="ddq2" valueReference="10" description="acceleration of joint 2 at the end of the step (state, inputs and time at the communication point)" causality="output" variability="continuous" initial="calculated" unit="rad/s2"/>
    <Float64 name="tau_f1" valueReference="11" description="friction torque applied at joint 1" causality="output" variability="continuous" initial="calculated" unit="N.m"/>
    <Float64 name="tau_f2" valueReference="12" description="friction torque applied at joint 2" causality="output" variability="continuous" initial="calculated" unit="N.m"/>
    <Float64 name="tau_d1" valueReference="13" description="disturbance torque applied at joint 1 (built-in plus d_ext1)" causality="output" variability="continuous" initial="calculated" unit="N.m"/>
    <Float64 name="tau_d2" valueReference="14" description="disturbance torque applied at joint 2 (built-in plus d_ext2)" causality="output" variability="continuous" initial="calculated" unit="N.m"/>
    <Float64 name="m1" valueReference="15" description="mass of link 1 (Table II)" causality="parameter" variability="fixed" initial="exact" unit="kg" start="10"/>
    <Float64 name="m2" valueReference="16" description="mass of link 2 without payload (Table II)" causality="parameter" variability="fixed" initial="exact" unit="kg" start="5"/>
    <Float64 name="l1" valueReference="17" description="length of link 1" causality="parameter" variability="fixed" initial="exact" unit="m" start="1"/>
    <Float64 name="l2" valueReference="18" description="length of link 2" causality="parameter" variability="fixed" initial="exact" unit="m" start="1"/>
    <Float64 name="lc1" valueReference="19" description="distance of the centre of mass of link 1 from joint 1" causality="parameter" variability="fixed" initial="exact" unit="m" start="0.5"/>
    <Float64 name="lc2" valueReference="20" description="distance of the centre of mass of link 2 from joint 2" causality="parameter" variability="fixed" initial="exact" unit="m" start="0.5"/>
    <Float64 name="I1" valueReference="21" description="moment of inertia of link 1 about its centre of mass" causality="parameter" variability="fixed" initial="exact" unit="kg.m2" start="0.8333333333333334"/>
    <Float64 name="I2" valueReference="22" description="moment of inertia of link 2 about its centre of mass" causality="parameter" variability="fixed" initial="exact" unit="kg.m2" start="0.4166666666666667"/>
    <Float64 name="g" valueReference="23" description="gravitational acceleration (arm in a vertical plane)" causality="parameter" variability="fixed" initial="exact" unit="m/s2" start="9.81"/>
    <Float64 name="m_load" valueReference="24" description="point payload at the tip of link 2, folded into link 2" causality="parameter" variability="fixed" initial="exact" unit="kg" start="0"/>
    <Float64 name="fv1" valueReference="25" description="viscous friction coefficient of joint 1" causality="parameter" variability="fixed" initial="exact" unit="N.m.s/rad" start="0"/>
    <Float64 name="fv2" valueReference="26" description="viscous friction coefficient of joint 2" causality="parameter" variability="fixed" initial="exact" unit="N.m.s/rad" start="0"/>
    <Float64 name="fc1" valueReference="27" description="Coulomb friction torque of joint 1" causality="parameter" variability="fixed" initial="exact" unit="N.m" start="0"/>
    <Float64 name="fc2" valueReference="28" description="Coulomb friction torque of joint 2" causality="parameter" variability="fixed" initial="exact" unit="N.m" start="0"/>
    <Float64 name="fs1" valueReference="29" description="static (breakaway) friction torque of joint 1, the Stribeck peak" causality="parameter" variability="fixed" initial="exact" unit="N.m" start="0"/>
    <Float64 name="fs2" valueReference="30" description="static (breakaway) friction torque of joint 2, the Stribeck peak" causality="parameter" variability="fixed" initial="exact" unit="N.m" start="0"/>
    <Float64 name="v_s" valueReference="31" description="Stribeck velocity" causality="parameter" variability="fixed" initial="exact" unit="rad/s" start="0.01"/>
    <Float64 name="v_t" valueReference="32" description="velocity scale of the smoothed sign tanh(dq/v_t)" causality="parameter" variability="fixed" initial="exact" unit="rad/s" start="0.001"/>
    <Float64 name="d_c1" valueReference="33" description="constant disturbance torque on joint 1" causality="parameter" variability="fixed" initial="exact" unit="N.m" start="0"/>
    <Float64 name="d_a1" valueReference="34" description="amplitude of the first disturbance sine on joint 1" causality="parameter" variability="fixed" initial="exact" unit="N.m" start="0"/>
    <Float64 name="d_w1" valueReference="35" description="frequency of the first disturbance sine on joint 1" causality="parameter" variability="fixed" initial="exact" unit="rad/s" start="0"/>
    <Float64 name="d_b1" valueReference="36" description="amplitude of the second disturbance sine on joint 1" causality="parameter" variability="fixed" initial="exact" unit="N.m" start="0"/>
    <Float64 name="d_v1" valueReference="37" description="frequency of the second disturbance sine on joint 1" causality="parameter" variability="fixed" initial="exact" unit="rad/s" start="0"/>
    <Float64 name="d_c2" valueReference="38" description="constant disturbance torque on joint 2" causality="parameter" variability="fixed" initial="exact" unit="N.m" start="0"/>
    <Float64 name="d_a2" valueReference="39" description="amplitude of the first disturbance sine on joint 2" causality="parameter" variability="fixed" initial="exact" unit="N.m" start="0"/>
    <Float64 name="d_w2" valueReference="40" description="frequency of the first disturbance sine on joint 2" causality="parameter" variability="fixed" initial="exact" unit="rad/s" start="0"/>
    <Float64 name="d_b2" valueReference="41" description="amplitude of the second disturbance sine on joint 2" causality="parameter" variability="fixed" initial="exact" unit="N.m" start="0"/>
    <Float64 name="d_v2" valueReference="42" description="frequency of the second disturbance sine on joint 2" causality="parameter" variability="fixed" initial="exact" unit="rad/s" start="0"/>
    <Float64 name="q1_start" valueReference="43" description="initial angle of joint 1" causality="parameter" variability="fixed" initial="exact" unit="rad" start="0"/>
    <Float64 name="q2_start" valueReference="44" description="initial angle of joint 2" causality="parameter" variability="fixed" initial="exact" unit="rad" start="0"/>
    <Float64 name="dq1_start" valueReference="45" description="initial velocity of joint 1" causality="parameter" variability="fixed" initial="exact" unit="rad/s" start="0"/>
    <Float64 name="dq2_start" valueReference="46" description="initial velocity of joint 2" causality="parameter" variability="fixed" initial="exact" unit="rad/s" start="0"/>
    <Float64 name="h_max" valueReference="47" description="largest internal RK4 sub-step" causality="parameter" variability="fixed" initial="exact" unit="s" start="0.0001"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="5"/>
    <Output valueReference="6"/>
    <Output valueReference="7"/>
    <Output valueReference="8"/>
    <Output valueReference="9"/>
    <Output valueReference="10"/>
    <Output valueReference="11"/>
    <Output valueReference="12"/>
    <Output valueReference="13"/>
    <Output valueReference="14"/>
    <InitialUnknown valueReference="5"/>
    <InitialUnknown valueReference="6"/>
    <InitialUnknown valueReference="7"/>
    <InitialUnknown valueReference="8"/>
    <InitialUnknown valueReference="9"/>
    <InitialUnknown valueReference="10"/>
    <InitialUnknown valueReference="11"/>
    <InitialUnknown valueReference="12"/>
    <InitialUnknown valueReference="13"/>
    <InitialUnknown valueReference="14"/>
  </ModelStructure>
</fmiModelDescription>
