<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="stepper" guid="{8c4e810f-3df3-4a00-8276-176fa3c9f000}"
  generationTool="hand-written (rths tests)" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="stepper" canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false" maxOutputDerivativeOrder="0" canGetAndSetFMUstate="false"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="mm"><BaseUnit m="1" factor="0.001"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.0009765625"/>
  <ModelVariables>
    <ScalarVariable name="u" valueReference="0" causality="input" variability="continuous"><Real start="0" unit="m"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="1" causality="output" variability="continuous" initial="exact"><Real start="0" unit="mm"/></ScalarVariable>
    <ScalarVariable name="bad" valueReference="2" causality="output" variability="continuous" initial="exact"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="nan_at" valueReference="3" causality="parameter" variability="fixed" initial="exact"><Real start="1e9"/></ScalarVariable>
    <ScalarVariable name="stop_at" valueReference="4" causality="parameter" variability="fixed" initial="exact"><Real start="1e9"/></ScalarVariable>
    <ScalarVariable name="internal_step" valueReference="5" causality="parameter" variability="fixed" initial="exact"><Real start="0.000244140625" min="1e-6" max="0.1"/></ScalarVariable>
    <ScalarVariable name="warn_at" valueReference="6" causality="parameter" variability="fixed" initial="exact"><Real start="1e9"/></ScalarVariable>
    <ScalarVariable name="count" valueReference="0" causality="output" variability="discrete" initial="exact"><Integer start="0"/></ScalarVariable>
    <ScalarVariable name="mode" valueReference="1" causality="input" variability="discrete"><Integer start="0" min="-5" max="5"/></ScalarVariable>
    <ScalarVariable name="rising" valueReference="0" causality="output" variability="discrete" initial="exact"><Boolean start="false"/></ScalarVariable>
    <ScalarVariable name="enable" valueReference="1" causality="input" variability="discrete"><Boolean start="true"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies=""/>
      <Unknown index="3" dependencies=""/>
      <Unknown index="8" dependencies=""/>
      <Unknown index="10" dependencies="1"/>
    </Outputs>
  </ModelStructure>
</fmiModelDescription>
