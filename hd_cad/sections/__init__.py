"""Exact 2D geometry of every part's transverse section: lines, arcs and B-splines
(primitives), biarcs, the flexspline ring, the rigid gear, the wave generator's cam and the
cup's body."""
