"""aresim: Ares-I flexible launch vehicle ascent simulation (Du, Wie & Whorton, AIAA 2008-6620)."""
__version__ = "0.1.0"
