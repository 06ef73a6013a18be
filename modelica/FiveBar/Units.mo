within FiveBar;
package Units "SI types with the names and attributes of Modelica.Units.SI"
  package SI "Subset of Modelica.Units.SI used by FiveBar"
    type Angle = Real(final quantity = "Angle", final unit = "rad", displayUnit = "deg");
    type AngularVelocity = Real(final quantity = "AngularVelocity", final unit = "rad/s");
    type AngularAcceleration = Real(final quantity = "AngularAcceleration", final unit = "rad/s2");
    type AngularMomentum = Real(final quantity = "AngularMomentum", final unit = "kg.m2/s");
    type Torque = Real(final quantity = "Torque", final unit = "N.m");
    type Force = Real(final quantity = "Force", final unit = "N");
    type Length = Real(final quantity = "Length", final unit = "m");
    type Position = Real(final quantity = "Length", final unit = "m");
    type Velocity = Real(final quantity = "Velocity", final unit = "m/s");
    type Mass = Real(final quantity = "Mass", final unit = "kg", min = 0);
    type MomentOfInertia = Real(final quantity = "MomentOfInertia", final unit = "kg.m2");
    type Acceleration = Real(final quantity = "Acceleration", final unit = "m/s2");
    type Energy = Real(final quantity = "Energy", final unit = "J");
    type Voltage = Real(final quantity = "ElectricPotential", final unit = "V");
    type Current = Real(final quantity = "ElectricCurrent", final unit = "A");
    type Resistance = Real(final quantity = "Resistance", final unit = "Ohm");
    type Inductance = Real(final quantity = "Inductance", final unit = "H");
    type Time = Real(final quantity = "Time", final unit = "s");
    type ElectricalTorqueConstant = Real(final quantity = "ElectricalTorqueConstant", final unit = "N.m/A");
    type RotationalDampingConstant = Real(final quantity = "RotationalDampingConstant", final unit = "N.m.s/rad");
    type ElectricalBackEMFConstant = Real(final quantity = "ElectricalBackEMFConstant", final unit = "V.s/rad");
    annotation(Documentation(info = "<html><p>Type declarations with the same names, quantities and units
as <code>Modelica.Units.SI</code>, so that the library checks in tools that cannot load the Modelica
Standard Library. With the standard library loaded, every <code>FiveBar.Units.SI.X</code> may be replaced by
<code>Modelica.Units.SI.X</code> (same name, same unit).</p></html>"));
  end SI;
  annotation(Documentation(info = "<html><p>Units of the FiveBar library (see <code>SI</code>).</p></html>"));
end Units;
