"""Minimal DAVE-ML 2.0 reader: the constants (``variableDef`` with an ``initialValue``) of a model file.

The NESC sphere and brick models are constants plus simple rate-damping formulas, which the TOML
vehicle files restate with their provenance; this reader lets the tests check them value by value
against the published ``.dml`` files instead of trusting a transcription.
"""
import xml.etree.ElementTree as ET

_NS = "{http://daveml.org/2010/DAVEML}"


def constants(path):
    """{varID: float} of every ``variableDef`` in ``path`` that carries an ``initialValue``.

    Parameters
    ----------
    path : str or Path
        A DAVE-ML file (``<DAVEfunc xmlns="http://daveml.org/2010/DAVEML">``).
    """
    root = ET.parse(path).getroot()
    out = {}
    for v in root.iter(f"{_NS}variableDef"):
        if "initialValue" in v.attrib:
            out[v.attrib["varID"]] = float(v.attrib["initialValue"])
    return out


def units(path):
    """{varID: units string} of every ``variableDef`` in ``path``."""
    root = ET.parse(path).getroot()
    return {v.attrib["varID"]: v.attrib.get("units", "") for v in root.iter(f"{_NS}variableDef")}
