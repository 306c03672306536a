"""The interference check: the flexspline deformed and placed by the kinematics, the exact
2D engine, the 3D mesh engine, the report and its plots."""
