"""hd_cad: harmonic drive gears with the double-circular-arc (DCA) tooth profile."""
__version__ = "0.1.0"
