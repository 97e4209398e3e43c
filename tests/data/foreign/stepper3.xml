<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="stepper3" instantiationToken="{3f0c6a52-7d1e-4b8a-9e61-0a5c2f3b7d01}"
  generationTool="hand-written (rths tests)" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="stepper3" canHandleVariableCommunicationStepSize="true" maxOutputDerivativeOrder="1"
    canGetAndSetFMUState="false" hasEventMode="false" providesIntermediateUpdate="false"/>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.0009765625"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="u" valueReference="1" causality="input" start="0"/>
    <Float64 name="y" valueReference="2" causality="output"/>
    <Float64 name="bad" valueReference="3" causality="output"/>
    <Float64 name="nan_at" valueReference="4" causality="parameter" variability="fixed" start="1e9"/>
    <Float64 name="stop_at" valueReference="5" causality="parameter" variability="fixed" start="1e9"/>
    <Float64 name="gain" valueReference="6" causality="parameter" variability="fixed" start="1" min="-100" max="100"/>
    <Float64 name="feed" valueReference="7" causality="parameter" variability="fixed" start="0"/>
    <Int32 name="count" valueReference="8" causality="output" variability="discrete"/>
    <Int32 name="mode" valueReference="9" causality="input" variability="discrete" start="0" min="-5" max="5"/>
    <Boolean name="rising" valueReference="10" causality="output" variability="discrete"/>
    <Boolean name="enable" valueReference="11" causality="input" variability="discrete" start="true"/>
    <String name="label" valueReference="12" causality="parameter" variability="fixed"><Start value="none"/></String>
    <Int32 name="label_length" valueReference="13" causality="output" variability="discrete"/>
    <UInt8 name="shift" valueReference="14" causality="parameter" variability="fixed" start="0"/>
    <Float64 name="vec" valueReference="15" causality="local"><Dimension start="3"/></Float64>
    <Binary name="blob" valueReference="16" causality="local" variability="discrete"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="2"/>
    <Output valueReference="3" dependencies=""/>
    <Output valueReference="8" dependencies=""/>
    <Output valueReference="10" dependencies="1"/>
    <Output valueReference="13" dependencies=""/>
  </ModelStructure>
</fmiModelDescription>
