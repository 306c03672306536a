"""Files in and out: design files (TOML), DXF sections, the FreeCAD macro and the parts'
provenance record."""
