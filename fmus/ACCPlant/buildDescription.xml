<?xml version="1.0" encoding="UTF-8"?>
<fmiBuildDescription fmiVersion="3.0">
  <BuildConfiguration modelIdentifier="ACCPlant" description="Shared library with the FMI 3.0 Model Exchange and Co-Simulation interfaces">
    <SourceFileSet language="C99">
      <SourceFile name="model.c"/>
      <SourceFile name="fmu_core.c"/>
      <SourceFile name="fmi3Functions.c"/>
      <IncludeDirectory name="."/>
    </SourceFileSet>
    <Library name="m" external="true" description="The C math library (libm)"/>
  </BuildConfiguration>
</fmiBuildDescription>
