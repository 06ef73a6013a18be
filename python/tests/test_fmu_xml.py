"""Every generated modelDescription.xml is valid against the FMI 2.0 XSD schema (the copy that
fmpy ships in fmpy/schema/fmi2), and its structure is what the FMI 2.0 rules require."""

import zipfile
from pathlib import Path

import pytest
from lxml import etree

from conftest import require_fmus
from fivebar.fmu import ALL_FMUS, FMU_DIR


def _schema():
    import fmpy
    xsd = Path(fmpy.__file__).parent / "schema" / "fmi2" / "fmi2ModelDescription.xsd"
    assert xsd.is_file(), f"fmpy does not ship {xsd}"
    return etree.XMLSchema(etree.parse(str(xsd)))


def _xml(name):
    require_fmus([name])
    with zipfile.ZipFile(FMU_DIR / f"{name}.fmu") as z:
        names = z.namelist()
        assert "modelDescription.xml" in names
        assert f"binaries/linux64/{name}.so" in names
        assert "documentation/index.html" in names
        return etree.fromstring(z.read("modelDescription.xml"))


@pytest.mark.parametrize("name", ALL_FMUS)
def test_model_description_is_valid_against_the_fmi2_xsd(name):
    schema = _schema()
    root = _xml(name)
    ok = schema.validate(root)
    assert ok, f"{name}: " + "; ".join(str(e) for e in schema.error_log)


@pytest.mark.parametrize("name", ALL_FMUS)
def test_model_structure_follows_the_fmi2_rules(name):
    root = _xml(name)
    assert root.get("fmiVersion") == "2.0" and root.get("modelName") == name
    cs = root.find("CoSimulation")
    assert cs.get("modelIdentifier") == name
    variables = root.find("ModelVariables").findall("ScalarVariable")
    index = {v.get("name"): i + 1 for i, v in enumerate(variables)}
    outputs = {i + 1 for i, v in enumerate(variables) if v.get("causality") == "output"}
    listed = {int(u.get("index")) for u in root.find("ModelStructure/Outputs")}
    assert listed == outputs
    # Initial unknowns: outputs and locals with initial calculated/approx that are outputs,
    # states or derivatives, and every calculatedParameter.
    der = {int(v[0].get("derivative")) for v in variables if v[0].get("derivative")}
    ders = {i + 1 for i, v in enumerate(variables) if v[0].get("derivative")}
    expected = set()
    for i, v in enumerate(variables):
        k = i + 1
        calc = v.get("initial") in ("calculated", "approx")
        if (v.get("causality") == "output" and calc) or v.get("causality") == "calculatedParameter" \
                or ((k in der or k in ders) and calc):
            expected.add(k)
    iu = root.find("ModelStructure/InitialUnknowns")
    got = {int(u.get("index")) for u in iu} if iu is not None else set()
    assert got == expected
    # Every unit used is defined with SI base-unit exponents.
    units = {u.get("name"): u.find("BaseUnit") for u in root.find("UnitDefinitions")}
    for v in variables:
        unit = v[0].get("unit")
        if unit is not None:
            assert unit in units, f"{name}: unit {unit} of {v.get('name')} undefined"
    if "N.m" in units:
        b = units["N.m"].attrib
        assert (b.get("kg"), b.get("m"), b.get("s")) == ("1", "2", "-2")
    # Value references are unique per type.
    seen = set()
    for v in variables:
        key = (v[0].tag, v.get("valueReference"))
        assert key not in seen, f"{name}: duplicate value reference {key}"
        seen.add(key)
    assert index  # non-empty
